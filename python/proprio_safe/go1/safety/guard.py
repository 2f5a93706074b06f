"""The runner's safety layer: checks on every outgoing command and the communication watchdog.

:class:`CommandSafety` runs, in this order, on each command that is not the damping command:

1. the NaN guard (:func:`~proprio_safe.go1.safety.sdk.check_finite_command`);
2. the torque guard (:class:`~proprio_safe.go1.safety.sdk.TorqueGuard`, motor law at the measured
   state within the motor limits);
3. the SDK's ``PowerProtect`` with the configured factor (it trips after its 6th consecutive
   over-limit call);
4. the SDK's ``PositionProtect`` (measured joints inside their ranges by a margin), only when
   asked (the runner asks once the robot stands).

Any failure is reported as a bit in the returned code (the caller then sends damping); a
command is never modified into something else.

Checks 1 and 2 run first as one fused pass over preallocated buffers (float64 arrays of 12,
every motor in servo mode, gains >= 0, the motor-law torque within its limit, evaluated as
:func:`~proprio_safe.lowlevel.motor_law_torque` does, which also proves every value finite); a
command that passes it passes both guards. Anything else (a damping-mode motor, a failure, a
wrong shape or type) goes through the two guards themselves, which decide and name the bad
value.
"""

from __future__ import annotations

import logging
import math

import numpy as np

from ...lowlevel import MODE_SERVO, NUM_MOTORS, TORQUE_LIMIT_TOLERANCE, LowState, MotorCommand
from .sdk import SAFETY_OK, Go1Safety, TorqueGuard, UnsafeCommandError, check_finite_command

_log = logging.getLogger(__name__)

#: Bits of a safety code (the ``safety`` field of the runner log).
SAFETY_NAN = 1
SAFETY_TORQUE = 2
SAFETY_POWER = 4
SAFETY_POSITION = 8
SAFETY_WATCHDOG = 16
SAFETY_CONTROLLER = 32
SAFETY_ENCODE = 64

_ALL_SERVO = bytes([MODE_SERVO]) * NUM_MOTORS
_ALL_TRUE_12 = b"\x01" * NUM_MOTORS

SAFETY_NAMES = {
    SAFETY_NAN: "nan_guard",
    SAFETY_TORQUE: "torque_guard",
    SAFETY_POWER: "power_protect",
    SAFETY_POSITION: "position_protect",
    SAFETY_WATCHDOG: "watchdog",
    SAFETY_CONTROLLER: "controller_error",
    SAFETY_ENCODE: "encode_error",
}


def safety_names(code: int) -> list[str]:
    """The names of the bits set in ``code``."""
    return [name for bit, name in SAFETY_NAMES.items() if code & bit]


class CommandSafety:
    """Checks outgoing commands against the measured state.

    Args:
        power_factor: PowerProtect factor (limit factor x 100 W, 1..10).
        position_limit: PositionProtect margin, rad.
        torque_guard: the torque guard (default: the URDF motor limits).

    Attributes:
        trips: count of failures per check name.
        last_message: what the last failure said, or None.
    """

    def __init__(
        self,
        power_factor: int,
        position_limit: float,
        torque_guard: TorqueGuard | None = None,
    ) -> None:
        self.sdk = Go1Safety()
        self._factor = int(power_factor)
        self._limit = float(position_limit)
        self._torque = torque_guard or TorqueGuard()
        self._bound = self._torque.limits + TORQUE_LIMIT_TOLERANCE
        self._law = np.zeros(NUM_MOTORS)
        self._tmp = np.zeros(NUM_MOTORS)
        self._ok = np.zeros(NUM_MOTORS, dtype=bool)
        self._gains = np.zeros(NUM_MOTORS, dtype=bool)
        self.trips = {SAFETY_NAMES[b]: 0 for b in (SAFETY_NAN, SAFETY_TORQUE, SAFETY_POWER,
                                                    SAFETY_POSITION)}
        self.last_message: str | None = None

    def _fail(self, bit: int, message: str) -> int:
        self.trips[SAFETY_NAMES[bit]] += 1
        self.last_message = message
        return bit

    def check(self, cmd: MotorCommand, state: LowState, *, position_protect: bool) -> int:
        """0 if ``cmd`` may be sent at ``state``, else the bit of the first failed check.

        PowerProtect runs (and keeps its counter) whenever the NaN and torque guards pass; it
        may set the modes of ``cmd`` to damping, as in the SDK, when it trips.
        """
        if not self._guards_pass(cmd, state):
            try:
                check_finite_command(cmd)
            except UnsafeCommandError as exc:
                return self._fail(SAFETY_NAN, str(exc))
            try:
                self._torque.check(cmd, state)
            except UnsafeCommandError as exc:
                return self._fail(SAFETY_TORQUE, str(exc))
        if self.sdk.power_protect(cmd, state, self._factor) != SAFETY_OK:
            return self._fail(
                SAFETY_POWER,
                f"PowerProtect: over {self._factor * 100} W for "
                f"{self.sdk.over_power_count} calls",
            )
        if position_protect and self.sdk.position_protect(cmd, state, self._limit) != SAFETY_OK:
            lo, hi = self.sdk.limits.protect_bounds(self._limit)
            q = np.asarray(state.q)
            i = int(np.argmax((q < lo) | (q > hi)))
            return self._fail(
                SAFETY_POSITION,
                f"PositionProtect: motor {i} at {q[i]:.4f} rad is outside "
                f"[{lo[i]:.4f}, {hi[i]:.4f}]",
            )
        return 0

    def _guards_pass(self, cmd: MotorCommand, state: LowState) -> bool:
        """The fused NaN + torque guard (see the module docs): True only if both pass; False
        also when it cannot tell (the guards then decide)."""
        arrays = (cmd.tau, cmd.q, cmd.dq, cmd.kp, cmd.kd, state.q, state.dq)
        for a in arrays:  # no broadcasting: a wrong shape or type is the guards' to name
            if not (type(a) is np.ndarray and a.shape == (NUM_MOTORS,) and a.dtype == np.float64):
                return False
        mode = cmd.mode
        if not (type(mode) is np.ndarray and mode.dtype == np.uint8
                and mode.shape == (NUM_MOTORS,) and mode.tobytes() == _ALL_SERVO):
            return False
        tau, q, dq, kp, kd, q_meas, dq_meas = arrays
        # Gains >= 0 (NaN fails), by a byte compare of a boolean buffer (cheaper than .all()).
        gains = self._gains
        if (np.greater_equal(kp, 0.0, out=gains).tobytes() != _ALL_TRUE_12
                or np.greater_equal(kd, 0.0, out=gains).tobytes() != _ALL_TRUE_12):
            return False
        # tau + kp (q_des - q) + kd (dq_des - dq), in motor_law_torque's order. A NaN or inf
        # anywhere in it makes the torque NaN or inf, which fails the bound: within the bound
        # means every value was finite.
        law, tmp = self._law, self._tmp
        np.subtract(q, q_meas, out=law)
        law *= kp
        law += tau
        np.subtract(dq, dq_meas, out=tmp)
        tmp *= kd
        law += tmp
        np.abs(law, out=law)
        return np.less_equal(law, self._bound, out=self._ok).tobytes() == _ALL_TRUE_12


class CommWatchdog:
    """Trips when no valid state arrived for longer than ``timeout_s``.

    Attributes:
        timeout: the timeout, s.
        last_feed: perf_counter time of the last valid state, or None before the first.
    """

    def __init__(self, timeout_s: float) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"timeout_s: {timeout_s!r} (expected > 0 s)")
        self.timeout = float(timeout_s)
        self.last_feed: float | None = None

    def feed(self, now: float) -> None:
        """A valid state arrived at ``now`` (s)."""
        self.last_feed = now

    def age(self, now: float) -> float:
        """Time since the last valid state, s (inf before the first)."""
        return math.inf if self.last_feed is None else now - self.last_feed

    def expired(self, now: float) -> bool:
        """True if the last valid state is older than the timeout (or there was none)."""
        return self.age(now) > self.timeout
