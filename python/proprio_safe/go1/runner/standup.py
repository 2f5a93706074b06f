"""Stand-up: joint PD toward the stand pose along a smooth interpolation from the measured pose.

The joint targets move from the joint angles measured when the stand-up starts to
:data:`STAND_Q` along the cubic ``s(u) = 3u^2 - 2u^3`` (``u = t / duration``), which starts and
ends at rest; the velocity target is the interpolation's derivative, so the PD does not brake
the motion it asks for. After ``duration`` the targets hold :data:`STAND_Q`.
"""

from __future__ import annotations

import math

import numpy as np

from ...lowlevel import NUM_LEGS, NUM_MOTORS, LowLevelError, MotorCommand

#: Stand pose per leg (hip, thigh, calf), rad: the Go1 home pose (docs/go1_facts.md).
STAND_LEG_Q = (0.0, 0.9, -1.8)
#: Stand pose of all 12 motors, rad.
STAND_Q = np.tile(np.array(STAND_LEG_Q), NUM_LEGS)


class StandUp:
    """The stand-up trajectory from ``q_start``.

    Args:
        q_start: measured joint angles at the start, rad, (12,).
        duration_s: interpolation time, s (> 0).
        kp: joint stiffness, N m/rad. kd: joint damping, N m s/rad.
        q_target: final joint angles, rad (default :data:`STAND_Q`).
    """

    def __init__(
        self,
        q_start: np.ndarray,
        duration_s: float,
        kp: float,
        kd: float,
        q_target: np.ndarray = STAND_Q,
    ) -> None:
        q0 = np.asarray(q_start, dtype=np.float64)
        q1 = np.asarray(q_target, dtype=np.float64)
        for name, q in (("q_start", q0), ("q_target", q1)):
            if q.shape != (NUM_MOTORS,) or not np.all(np.isfinite(q)):
                raise LowLevelError(f"StandUp.{name}: {q!r} (expected 12 finite angles in rad)")
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ValueError(f"StandUp.duration_s: {duration_s!r} (expected > 0 s)")
        self._q0 = q0.copy()
        self._delta = q1 - q0
        self._duration = float(duration_s)
        self._cmd = MotorCommand.zeros()
        self._cmd.kp[:] = kp
        self._cmd.kd[:] = kd

    @property
    def duration(self) -> float:
        """Interpolation time, s."""
        return self._duration

    def done(self, t: float) -> bool:
        """True once the interpolation is over at time ``t`` (s since the start)."""
        return t >= self._duration

    def command(self, t: float) -> MotorCommand:
        """The PD command at ``t`` s after the start (a new command)."""
        u = min(max(t / self._duration, 0.0), 1.0)
        s = u * u * (3.0 - 2.0 * u)
        ds = 6.0 * u * (1.0 - u) / self._duration
        cmd = self._cmd.copy()
        cmd.q[:] = self._q0 + s * self._delta
        cmd.dq[:] = ds * self._delta
        return cmd
