"""The Go1 low-level interface as plain data: what a ``LowState`` carries in and a ``LowCmd`` out.

These two classes are the only currency between the robot (or the simulator, or the emulator)
and the controller. Their fields are exactly the per-motor and sensor fields of the Go1
``unitree_legged_sdk`` 3.8 structs, in SI units, motor order FR, FL, RR, RL x (hip, thigh, calf).
No ground truth ever travels in a :class:`LowState`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ProprioSafeError

NUM_MOTORS = 12
NUM_LEGS = 4
LEG_NAMES = ("FR", "FL", "RR", "RL")
JOINT_NAMES = ("hip", "thigh", "calf")
MOTOR_NAMES = tuple(f"{leg}_{joint}" for leg in LEG_NAMES for joint in JOINT_NAMES)

#: Go1 motor torque limits (N m) per motor, hip/thigh/calf, from the URDF effort limits. The
#: Rust controller clamps with the same per-joint values (``robot::TORQUE_LIMITS``; a test
#: checks that the two agree).
TORQUE_LIMITS = np.tile(np.array([23.7, 23.7, 35.55]), NUM_LEGS)

#: Round-off allowance of a torque check against :data:`TORQUE_LIMITS`, N m. A controller that
#: clamps the motor-law torque to exactly the limit computes ``tau_ff = clamp(total) - damping``;
#: re-evaluating ``tau_ff + damping`` in another order can land a few ulp (~1e-14 N m) past the
#: limit. 1e-9 N m covers that with a wide berth and is far below the wire's torque resolution
#: (1/256 N m), so it never admits a torque the motor could tell apart from the limit.
TORQUE_LIMIT_TOLERANCE = 1e-9

#: Motor mode bytes of the SDK (comm.h).
MODE_SERVO = 0x0A
MODE_DAMPING = 0x00


_SERVO_MODES = np.full(NUM_MOTORS, MODE_SERVO, dtype=np.uint8)


def servo_modes() -> np.ndarray:
    """A fresh (12,) uint8 array of :data:`MODE_SERVO` (a copy of one template: a tenth of the
    cost of ``np.full`` in a 500 Hz loop)."""
    return _SERVO_MODES.copy()


class LowLevelError(ProprioSafeError, ValueError):
    """A low-level message had a missing, mis-shaped or non-finite field."""


def _as_array(
    name: str, value: object, shape: tuple[int, ...], *, finite: bool = True
) -> np.ndarray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != shape:
        raise LowLevelError(f"{name}: got shape {arr.shape}, expected {shape}")
    if finite and not np.all(np.isfinite(arr)):
        bad = arr[~np.isfinite(arr)].ravel()[0]
        raise LowLevelError(f"{name}: value {bad} is not finite (expected finite numbers)")
    return arr


@dataclass
class LowState:
    """Proprioceptive state of a Go1, one tick.

    Attributes:
        quaternion: IMU orientation (w, x, y, z), body to world, normalised.
        gyroscope: IMU angular velocity in the body (IMU) frame, rad/s.
        accelerometer: IMU specific force in the body frame, m/s^2 (reads +9.81 z at rest).
        q: motor positions, rad, shape (12,).
        dq: motor velocities, rad/s, shape (12,).
        tau_est: motor torque estimates, N m, shape (12,).
        foot_force: foot force sensor readings (sensor units, proportional to the normal force),
            shape (4,), order FR, FL, RR, RL.
        tick: robot time in milliseconds (uint32 on the wire).
        wireless_remote: the 40 raw bytes of the wireless remote.
    """

    quaternion: np.ndarray
    gyroscope: np.ndarray
    accelerometer: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    tau_est: np.ndarray
    foot_force: np.ndarray
    tick: int = 0
    wireless_remote: bytes = field(default=bytes(40))

    def validate(self) -> LowState:
        """Checks every field's shape and finiteness; returns self (raises LowLevelError)."""
        self.quaternion = _as_array("LowState.quaternion", self.quaternion, (4,))
        norm = float(np.linalg.norm(self.quaternion))
        if not 0.9 < norm < 1.1:
            raise LowLevelError(
                f"LowState.quaternion: norm {norm:.4f} is not close to 1 "
                "(expected a unit quaternion)"
            )
        self.gyroscope = _as_array("LowState.gyroscope", self.gyroscope, (3,))
        self.accelerometer = _as_array("LowState.accelerometer", self.accelerometer, (3,))
        self.q = _as_array("LowState.q", self.q, (NUM_MOTORS,))
        self.dq = _as_array("LowState.dq", self.dq, (NUM_MOTORS,))
        self.tau_est = _as_array("LowState.tau_est", self.tau_est, (NUM_MOTORS,))
        self.foot_force = _as_array("LowState.foot_force", self.foot_force, (NUM_LEGS,))
        if not isinstance(self.tick, (int, np.integer)) or not 0 <= int(self.tick) < 2**32:
            raise LowLevelError(f"LowState.tick: {self.tick!r} is not a uint32 millisecond count")
        if len(self.wireless_remote) != 40:
            raise LowLevelError(
                f"LowState.wireless_remote: got {len(self.wireless_remote)} bytes, expected 40"
            )
        return self

    def copy(self) -> LowState:
        """A deep copy (arrays copied)."""
        return LowState(
            quaternion=np.array(self.quaternion, dtype=np.float64),
            gyroscope=np.array(self.gyroscope, dtype=np.float64),
            accelerometer=np.array(self.accelerometer, dtype=np.float64),
            q=np.array(self.q, dtype=np.float64),
            dq=np.array(self.dq, dtype=np.float64),
            tau_est=np.array(self.tau_est, dtype=np.float64),
            foot_force=np.array(self.foot_force, dtype=np.float64),
            tick=int(self.tick),
            wireless_remote=bytes(self.wireless_remote),
        )


@dataclass
class MotorCommand:
    """Per-motor command of a Go1 ``LowCmd``, applied with the Go1 motor law

    ``tau = tau_ff + kp * (q_des - q) + kd * (dq_des - dq)``, clamped to :data:`TORQUE_LIMITS`.

    Attributes:
        tau: feed-forward torque, N m, shape (12,).
        q: desired position, rad, shape (12,).
        dq: desired velocity, rad/s, shape (12,).
        kp: position gain, N m/rad, shape (12,), >= 0.
        kd: velocity gain, N m s/rad, shape (12,), >= 0.
        mode: motor mode byte per motor (0x0A servo, 0x00 damping).
    """

    tau: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    mode: np.ndarray = field(default_factory=servo_modes)

    @classmethod
    def zeros(cls) -> MotorCommand:
        """A command that applies no torque (all fields zero, servo mode)."""
        z = np.zeros(NUM_MOTORS)
        return cls(tau=z.copy(), q=z.copy(), dq=z.copy(), kp=z.copy(), kd=z.copy())

    @classmethod
    def damping(cls, kd: float = 2.0) -> MotorCommand:
        """Pure damping on every motor: zero torque, zero stiffness, ``kd`` (N m s/rad)."""
        cmd = cls.zeros()
        cmd.kd[:] = kd
        return cmd

    def validate(self) -> MotorCommand:
        """Checks shapes, finiteness and non-negative gains; returns self.

        Raises :class:`LowLevelError` naming the field, the value and what was expected.
        """
        names = ("tau", "q", "dq", "kp", "kd")
        arrays = [np.asarray(getattr(self, n), dtype=np.float64) for n in names]
        # Fast path (every simulation tick): one stacked check; the slow path names the field.
        stacked = np.stack(arrays) if all(a.shape == (NUM_MOTORS,) for a in arrays) else None
        if stacked is None or not np.isfinite(stacked).all() or (stacked[3:] < 0).any():
            for name in names:
                _as_array(f"MotorCommand.{name}", getattr(self, name), (NUM_MOTORS,))
            for name in ("kp", "kd"):
                arr = np.asarray(getattr(self, name), dtype=np.float64)
                if np.any(arr < 0):
                    raise LowLevelError(
                        f"MotorCommand.{name}: value {arr[arr < 0][0]} is negative (expected >= 0)"
                    )
        for name, arr in zip(names, arrays):
            setattr(self, name, arr)
        mode = np.asarray(self.mode)
        if mode.shape != (NUM_MOTORS,):
            raise LowLevelError(f"MotorCommand.mode: got shape {mode.shape}, expected (12,)")
        bad = (mode != MODE_SERVO) & (mode != MODE_DAMPING)
        if bad.any():
            raise LowLevelError(
                f"MotorCommand.mode: value {mode[bad][0]!r} is not 0x0A (servo) or 0x00 (damping)"
            )
        self.mode = mode.astype(np.uint8)
        return self

    def copy(self) -> MotorCommand:
        """A deep copy."""
        return MotorCommand(
            tau=np.array(self.tau, dtype=np.float64),
            q=np.array(self.q, dtype=np.float64),
            dq=np.array(self.dq, dtype=np.float64),
            kp=np.array(self.kp, dtype=np.float64),
            kd=np.array(self.kd, dtype=np.float64),
            mode=np.array(self.mode, dtype=np.uint8),
        )


def motor_law_torque(cmd: MotorCommand, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The torque the Go1 motor law asks for at the measured ``q`` (rad), ``dq`` (rad/s), N m,
    before the motor's clamp: ``tau + kp (q_des - q) + kd (dq_des - dq)`` in servo mode and
    ``-kd dq`` in damping mode (0x00), as the robot's motor driver does.

    The one formula that both the simulated motors (:func:`motor_law`) and the runner's torque
    guard (:class:`proprio_safe.go1.safety.sdk.TorqueGuard`) evaluate.
    """
    kd = np.asarray(cmd.kd)
    tau = (
        np.asarray(cmd.tau)
        + np.asarray(cmd.kp) * (np.asarray(cmd.q) - q)
        + kd * (np.asarray(cmd.dq) - dq)
    )
    servo = np.asarray(cmd.mode) == MODE_SERVO
    if not servo.all():
        tau = np.where(servo, tau, -kd * dq)
    return tau


def motor_law(cmd: MotorCommand, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """The Go1 motor law, torques in N m clamped to :data:`TORQUE_LIMITS`
    (:func:`motor_law_torque`, then the clamp)."""
    return np.clip(motor_law_torque(cmd, q, dq), -TORQUE_LIMITS, TORQUE_LIMITS)
