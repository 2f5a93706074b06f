"""The SDK's safety functions for the Go1, reproduced exactly, plus guards for outgoing commands.

:class:`Go1Safety` mirrors ``unitree_legged_sdk`` 3.8 ``Safety(LeggedType.Go1)``
(docs/go1_facts.md; the arithmetic below was read from the library's machine code and is
checked against it by tests):

* ``position_limit`` clamps every commanded q in float32, unconditionally (PosStopF included).
* ``power_protect`` sums ``|tauEst * dq|`` (float32 products, float64 sum) over motors 0..11,
  compares it with ``factor / 10 * WattLimit`` W, and keeps an over-limit counter in 0..10;
  above 5 it switches all 12 motors to damping and returns -1.
* ``position_protect`` trips when any measured q lies strictly outside its joint range shrunk
  by ``limit`` rad; it then switches all 12 motors to damping and returns -1.

Like the SDK they modify the command in place and return 1 (ok) or -1 (tripped). Where the SDK
prints, these log a warning on the ``proprio_safe.go1.safety.sdk`` logger.

The guards (:func:`check_finite_command`, :class:`TorqueGuard`) never modify a command: they
raise :class:`UnsafeCommandError` naming the motor, the value and the limit, so that the caller
can send a damping command instead.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ...errors import ProprioSafeError
from ...lowlevel import (
    JOINT_NAMES,
    LEG_NAMES,
    MODE_DAMPING,
    MOTOR_NAMES,
    NUM_MOTORS,
    TORQUE_LIMIT_TOLERANCE,
    TORQUE_LIMITS,
    LowState,
    MotorCommand,
    motor_law_torque,
)
from ..protocol.values import COMMAND_MODES

_log = logging.getLogger(__name__)

SAFETY_OK = 1
SAFETY_TRIPPED = -1

# PowerProtect compares a sum of 12 float32 products with its limit. Rounding tauEst and dq to
# float32 and each product to float32 moves the sum by < 2e-7 relative; outside this band
# around the limit the float64 sum gives the SDK's decision, inside it the exact sum decides.
_POWER_EXACT_BAND = 1e-5

_RIGHT_LEGS = ("FR", "RR")
_NONE_OUTSIDE = bytes(NUM_MOTORS)  # their hip range is mirrored: [-hip_max, -hip_min]


@dataclass(frozen=True)
class JointLimits:
    """Joint ranges the SDK's Safety class uses, rad (Go1 values from safety.cpp / go1_const.h).

    The hip range applies to the left legs; right legs (FR, RR) use ``[-hip_max, -hip_min]``.
    """

    hip_max: float = 1.047
    hip_min: float = -1.047
    thigh_max: float = 2.966
    thigh_min: float = -0.663
    calf_max: float = -0.837
    calf_min: float = -2.721

    def ranges(self) -> tuple[tuple[float, float], ...]:
        """(min, max) per motor, FR, FL, RR, RL x hip, thigh, calf, right hips mirrored."""
        out = []
        for leg in LEG_NAMES:
            for joint in JOINT_NAMES:
                lo, hi = getattr(self, f"{joint}_min"), getattr(self, f"{joint}_max")
                out.append((-hi, -lo) if joint == "hip" and leg in _RIGHT_LEGS else (lo, hi))
        return tuple(out)

    def protect_bounds(self, limit: float) -> tuple[np.ndarray, np.ndarray]:
        """Trip bounds of ``position_protect``: ``(min + limit, max - limit)`` per motor, in
        float64 and computed as the SDK does (right hips: ``limit - hip_max``,
        ``-hip_min - limit``)."""
        lower, upper = [], []
        for leg in LEG_NAMES:
            for joint in JOINT_NAMES:
                lo, hi = getattr(self, f"{joint}_min"), getattr(self, f"{joint}_max")
                if joint == "hip" and leg in _RIGHT_LEGS:
                    lower.append(limit - hi)
                    upper.append(-lo - limit)
                else:
                    lower.append(lo + limit)
                    upper.append(hi - limit)
        return np.array(lower), np.array(upper)


#: The Go1 limits of ``Safety(LeggedType.Go1)``.
GO1_LIMITS = JointLimits()


class Go1Safety:
    """``Safety(LeggedType.Go1)`` of unitree_legged_sdk 3.8, with the same state and outputs.

    Attributes:
        limits: joint ranges (rad).
        watt_limit: ``WattLimit`` (W), 1000 as in the SDK; the power limit is
            ``factor / 10 * watt_limit``.
        over_power_count: ``Wcount``, the over-limit counter (0..10).
    """

    def __init__(self, limits: JointLimits = GO1_LIMITS, watt_limit: int = 1000) -> None:
        self.limits = limits
        self.watt_limit = int(watt_limit)
        self.over_power_count = 0
        ranges = np.array(limits.ranges(), dtype=np.float32)
        self._clamp_lo = ranges[:, 0].astype(np.float64)  # the SDK clamps with float bounds
        self._clamp_hi = ranges[:, 1].astype(np.float64)
        self._bounds_limit: float | None = None
        self._lower = self._upper = np.empty(0)
        self._abs_tau = np.zeros(NUM_MOTORS)  # per-call buffers of the hot path
        self._abs_dq = np.zeros(NUM_MOTORS)
        self._below = np.zeros(NUM_MOTORS, dtype=bool)
        self._above = np.zeros(NUM_MOTORS, dtype=bool)

    def position_limit(self, cmd: MotorCommand) -> None:
        """Clamps ``cmd.q`` of all 12 motors into the joint ranges, in place (SDK
        ``PositionLimit``). Unconditional: a PosStopF target is clamped too. NaN stays NaN.

        The SDK clamps the float32 q against float32 bounds; clamping the float64 q against the
        same bounds encodes to the same float32 (rounding is monotone).
        """
        if isinstance(cmd.q, np.ndarray) and cmd.q.dtype == np.float64:
            np.clip(cmd.q, self._clamp_lo, self._clamp_hi, out=cmd.q)
        else:
            cmd.q = np.clip(np.asarray(cmd.q, dtype=np.float64), self._clamp_lo, self._clamp_hi)

    def power_protect(self, cmd: MotorCommand, state: LowState, factor: int) -> int:
        """SDK ``PowerProtect``: returns 1, or -1 after setting all 12 modes to damping.

        ``factor`` is clamped to 1..10 (values above 10 become 10, values <= 0 become 1); the
        limit is ``factor / 10 * watt_limit`` W. The counter rises by 1 (at most 10) when the
        power exceeds the limit, falls by 1 (at least 0) when it does not, and stays when the
        power is NaN; the call trips while the counter is above 5.
        """
        factor = int(factor)
        factor = 10 if factor > 10 else (1 if factor <= 0 else factor)
        limit = factor / 10.0 * float(self.watt_limit)
        power = self._power_float64(state)
        if not (math.isfinite(power) and abs(power - limit) > _POWER_EXACT_BAND * limit):
            power = self._power_float32(state)  # near the limit, or not finite: the SDK's sum
        if power > limit:
            self.over_power_count = min(self.over_power_count + 1, 10)
        elif power <= limit:
            self.over_power_count = max(self.over_power_count - 1, 0)
        if self.over_power_count > 5:
            cmd.mode[:NUM_MOTORS] = MODE_DAMPING
            _log.warning(
                "Power protection: %.1f W over the %.1f W limit for %d calls; damping all motors",
                power,
                limit,
                self.over_power_count,
            )
            return SAFETY_TRIPPED
        return SAFETY_OK

    def _power_float64(self, state: LowState) -> float:
        """sum |tauEst dq| in float64 (W): within 1e-6 relative of the SDK's float32 sum."""
        tau, dq = state.tau_est, state.dq
        if (type(tau) is np.ndarray and type(dq) is np.ndarray and tau.dtype == dq.dtype
                == np.float64 and tau.shape == dq.shape == (NUM_MOTORS,)):  # no temporaries
            return float(np.abs(tau, out=self._abs_tau) @ np.abs(dq, out=self._abs_dq))
        return float(np.abs(tau) @ np.abs(dq))

    @staticmethod
    def _power_float32(state: LowState) -> float:
        """The SDK's sum: float32 products, summed in float64 in motor order (W)."""
        with np.errstate(over="ignore", invalid="ignore"):  # float32 overflow gives inf, as in C
            products = np.abs(
                np.asarray(state.tau_est, dtype=np.float32) * np.asarray(state.dq, dtype=np.float32)
            )
        power = 0.0
        for p in products[:NUM_MOTORS].tolist():  # sequential float64 sum, as the SDK
            power += p
        return power

    def position_protect(self, cmd: MotorCommand, state: LowState, limit: float = 0.087) -> int:
        """SDK ``PositionProtect``: returns 1, or -1 after setting all 12 modes to damping when
        any measured q lies strictly outside ``[min + limit, max - limit]`` (rad)."""
        limit = float(limit)
        if limit != self._bounds_limit:
            self._lower, self._upper = self.limits.protect_bounds(limit)
            self._bounds_limit = limit
        q = np.asarray(state.q, dtype=np.float64)
        if q.shape == (NUM_MOTORS,):  # into preallocated buffers; one byte compare
            np.less(q, self._lower, out=self._below)
            outside = np.logical_or(np.greater(q, self._upper, out=self._above), self._below,
                                    out=self._above)
            if outside.tobytes() == _NONE_OUTSIDE:
                return SAFETY_OK
        else:
            outside = (q < self._lower) | (q > self._upper)
            if not outside.any():
                return SAFETY_OK
        cmd.mode[:NUM_MOTORS] = MODE_DAMPING
        for i in np.flatnonzero(outside):
            _log.warning(
                "Position protection: %s at %.4f rad is outside [%.4f, %.4f]",
                MOTOR_NAMES[i],
                q[i],
                self._lower[i],
                self._upper[i],
            )
        return SAFETY_TRIPPED


class UnsafeCommandError(ProprioSafeError, ValueError):
    """An outgoing motor command failed a guard; the message names motor, value and limit."""


_COMMAND_FIELDS = ("tau", "q", "dq", "kp", "kd")
_GAIN_FIELDS = ("kp", "kd")


def _command_array(cmd: MotorCommand, name: str) -> np.ndarray:
    arr = np.asarray(getattr(cmd, name), dtype=np.float64)
    if arr.shape != (NUM_MOTORS,):
        raise UnsafeCommandError(f"MotorCommand.{name}: shape {arr.shape}, expected (12,)")
    return arr


def _mode_bytes(mode: object) -> bytes:
    """The 12 mode values as bytes; UnsafeCommandError if they are not 12 bytes."""
    if isinstance(mode, np.ndarray) and mode.dtype == np.uint8 and mode.shape == (NUM_MOTORS,):
        return mode.tobytes()
    arr = np.asarray(mode)
    if (
        arr.shape != (NUM_MOTORS,)
        or arr.dtype.kind not in "iu"
        or (arr < 0).any()
        or (arr > 255).any()
    ):
        raise UnsafeCommandError(
            f"MotorCommand.mode: {arr.tolist()!r} (expected 12 mode bytes, 0x0A or 0x00)"
        )
    return bytes(arr.astype(np.uint8))


def check_finite_command(cmd: MotorCommand) -> None:
    """NaN guard: every tau, q, dq, kp, kd is finite, the gains are >= 0 and every mode is servo
    (0x0A) or damping (0x00). Raises :class:`UnsafeCommandError` naming the first bad value."""
    arrays = [_command_array(cmd, name) for name in _COMMAND_FIELDS]
    values = np.concatenate(arrays).tolist()
    mode = _mode_bytes(cmd.mode)
    # Fast filter: the sum is finite iff no value is NaN/inf (or it overflowed, see below).
    if math.isfinite(sum(values)) and min(values[3 * NUM_MOTORS :]) >= 0.0:
        if set(mode) <= COMMAND_MODES:
            return
    for name, arr in zip(_COMMAND_FIELDS, arrays):
        bad = ~np.isfinite(arr)
        if name in _GAIN_FIELDS:
            bad |= arr < 0
        if bad.any():
            i = int(np.argmax(bad))
            raise UnsafeCommandError(
                f"MotorCommand.{name}[{i}] ({MOTOR_NAMES[i]}): value {float(arr[i])!r} "
                f"(expected a finite{' non-negative' if name in _GAIN_FIELDS else ''} number)"
            )
    for i, m in enumerate(mode):
        if m not in COMMAND_MODES:
            raise UnsafeCommandError(
                f"MotorCommand.mode[{i}] ({MOTOR_NAMES[i]}): 0x{m:02x} at motor {i} "
                "(expected 0x0A servo or 0x00 damping)"
            )
    # Only reached when finite values overflowed the fast sum: the command is fine.


class TorqueGuard:
    """Rejects commands that ask a motor for more torque than it has.

    With a measured state, the checked torque is the motor law at that state before the motor's
    own clamp (:func:`proprio_safe.lowlevel.motor_law_torque`, the formula the simulated motors
    use): ``tau + kp (q_des - q) + kd (dq_des - dq)`` in servo mode and ``-kd dq`` in damping
    mode; without one, the feed-forward ``tau``. The motor would silently saturate such a
    command; the guard makes it an error instead.

    The state must be the one the command was computed from: a controller that clamps the
    motor-law torque does so at the state it saw, and the same command re-evaluated at a newer
    state (the loop ran late, a fresher packet arrived) can exceed the limit although nothing
    is wrong. A torque passes when ``|torque| <= limit + TORQUE_LIMIT_TOLERANCE``
    (:data:`proprio_safe.lowlevel.TORQUE_LIMIT_TOLERANCE`, 1e-9 N m: float round-off only).

    Attributes:
        limits: per-motor torque limit, N m, shape (12,) (default: the URDF effort limits,
            :data:`proprio_safe.lowlevel.TORQUE_LIMITS`, the values the controller clamps to).
    """

    def __init__(self, limits: np.ndarray = TORQUE_LIMITS) -> None:
        limits = np.asarray(limits, dtype=np.float64)
        if limits.shape != (NUM_MOTORS,) or not np.all(np.isfinite(limits) & (limits > 0)):
            raise ValueError(
                f"TorqueGuard.limits: {limits!r} (expected 12 finite positive torques in N m)"
            )
        self.limits = limits
        self._bound = limits + TORQUE_LIMIT_TOLERANCE

    def torque(self, cmd: MotorCommand, state: LowState | None = None) -> np.ndarray:
        """The checked torque per motor, N m (see the class docstring)."""
        for name in _COMMAND_FIELDS:
            value = getattr(cmd, name)
            if not (type(value) is np.ndarray and value.shape == (NUM_MOTORS,)):
                _command_array(cmd, name)  # an UnsafeCommandError naming the field
        if state is None:
            return np.array(cmd.tau, dtype=np.float64)
        _mode_bytes(cmd.mode)
        return motor_law_torque(cmd, state.q, state.dq)

    def check(self, cmd: MotorCommand, state: LowState | None = None) -> None:
        """Raises :class:`UnsafeCommandError` if any motor's torque exceeds its limit (by more
        than the round-off tolerance) at ``state``, the state ``cmd`` was computed from."""
        torque = self.torque(cmd, state)
        ok = np.abs(torque) <= self._bound  # False for NaN
        if ok.all():
            return
        i = int(np.argmax(~ok))
        what = "feed-forward torque" if state is None else "motor-law torque"
        raise UnsafeCommandError(
            f"MotorCommand {MOTOR_NAMES[i]} (motor {i}): {what} {float(torque[i])!r} N m exceeds "
            f"the limit {float(self.limits[i])!r} N m"
        )
