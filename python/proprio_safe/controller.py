"""The locomotion controller: Go1 ``LowState`` fields and a user command in, motor commands out.

A thin wrapper over the Rust ``_core.Controller``, which runs one 500 Hz tick: leg kinematics,
state source (the estimator, or a supplied base state), gait, footholds and swing, the CBF-MPC
(a problem every MPC step and at every contact switch, solved inline or on the controller's
solver thread: ``config.mpc.execution`` and ``config.mpc.latency_ticks``, docs/async_mpc.md),
and stance/swing leg torques. :meth:`Controller.step` releases the GIL while the tick runs.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from . import _core
from .config import ControllerConfig
from .errors import InputError
from .lowlevel import LowState, MotorCommand, servo_modes

GAITS = ("stand", "trot", "walk", "pace", "bound")


#: How many MPC solve times a :class:`Controller` keeps (at ~65 solves/s, about 33 min).
SOLVE_TIMES_KEPT = 1 << 17


def latency_ticks_for(solve_time_s: float, dt: float = 0.002) -> int:
    """The MPC latency in control ticks that covers a measured solve time: ceil(solve / dt).

    Use it for ``ControllerConfig().mpc.latency_ticks`` so that a simulation applies each MPC
    solution as late as the robot would (e.g. a 6.5 ms solve at dt = 0.002 s gives 4 ticks).

    Args:
        solve_time_s: solve wall time, s (e.g. a p99 from ``Controller.solve_times_ms()``).
        dt: control period, s.

    Raises:
        ValueError: a non-finite or negative solve time, or a non-positive period.
    """
    if not (math.isfinite(solve_time_s) and solve_time_s >= 0.0):
        raise ValueError(f"solve_time_s: {solve_time_s!r} is not a finite time >= 0")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ValueError(f"dt: {dt!r} is not a finite period > 0")
    # The tolerance keeps an exact multiple (0.006 s / 0.002 s) from rounding up a tick.
    return max(0, math.ceil(solve_time_s / dt - 1e-9))


_COMMAND_DEFAULTS: dict[str, Any] = _core.command_defaults()


@dataclass(frozen=True)
class Command:
    """A user command; defaults (trotting in place at 0.28 m) and ranges are the core's.

    Attributes:
        vx: forward velocity in the heading frame, m/s.
        vy: lateral velocity (left positive), m/s.
        yaw_rate: yaw rate, rad/s (counter-clockwise positive).
        body_height: trunk origin height above the support plane, m.
        gait: one of ``stand``, ``trot``, ``walk``, ``pace``, ``bound``.
        pitch: body pitch offset from the slope-aligned attitude, rad (positive nose down).
        roll: body roll offset from the slope-aligned attitude, rad.
    """

    vx: float = _COMMAND_DEFAULTS["vx"]
    vy: float = _COMMAND_DEFAULTS["vy"]
    yaw_rate: float = _COMMAND_DEFAULTS["yaw_rate"]
    body_height: float = _COMMAND_DEFAULTS["body_height"]
    gait: str = _COMMAND_DEFAULTS["gait"]
    pitch: float = _COMMAND_DEFAULTS["pitch"]
    roll: float = _COMMAND_DEFAULTS["roll"]

    def validate(self) -> Command:
        """Checks the command by the core (finite, in range, a known gait); returns self.
        Raises :class:`~proprio_safe.errors.InputError` (a ValueError) naming the field."""
        for name in ("vx", "vy", "yaw_rate", "body_height", "pitch", "roll"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"command.{name}: {v!r} is not a finite number")
        if not isinstance(self.gait, str):
            raise InputError(f"command.gait: {self.gait!r} is not one of {', '.join(GAITS)}")
        _core.check_command(self)
        return self


@dataclass(frozen=True)
class BaseState:
    """A base state supplied from outside (``state_source="truth"``), world frame.

    Attributes:
        position: trunk origin, m.
        quaternion: orientation (w, x, y, z), body to world.
        velocity_world: trunk origin velocity, m/s.
        omega_body: angular velocity in the body frame, rad/s.
        plane_normal: support plane unit normal (pointing up).
        plane_d: support plane offset: ``n . p + d = 0``, m.
    """

    position: np.ndarray
    quaternion: np.ndarray
    velocity_world: np.ndarray
    omega_body: np.ndarray
    plane_normal: np.ndarray
    plane_d: float


def standing_position(state: LowState, foot_radius: float = 0.02) -> np.ndarray:
    """Trunk position (0, 0, h) of a robot standing on flat ground z = 0 with the orientation
    and joint angles of ``state``: h is the mean foot height below the trunk plus the foot
    radius (m)."""
    w, x, y, z = np.asarray(state.quaternion, float) / np.linalg.norm(state.quaternion)
    r_row_z = np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])
    q = np.asarray(state.q, float)
    feet_z = [r_row_z @ _core.foot_position(leg, q[3 * leg : 3 * leg + 3]) for leg in range(4)]
    return np.array([0.0, 0.0, foot_radius - float(np.mean(feet_z))])


class Controller:
    """The Go1 locomotion controller (Rust core).

    Args:
        config: the configuration; its ``state_source`` decides whether :meth:`step` takes the
            base state from the estimator (``"estimate"``) or from its ``base`` argument
            (``"truth"``).
    """

    def __init__(self, config: Optional[ControllerConfig] = None) -> None:
        self.config = (config or ControllerConfig()).validate()
        self._core = _core.Controller(self.config.to_dict())
        self._solve_ms: deque[float] = deque(maxlen=SOLVE_TIMES_KEPT)
        self._on_truth = self.config.state_source == "truth"

    @property
    def state_source(self) -> str:
        """``"estimate"`` or ``"truth"``: where the base state comes from."""
        return self.config.state_source

    def reset(self, state: LowState, *, position: Optional[np.ndarray] = None) -> None:
        """Resets gait, reference, MPC and estimator at the current pose.

        Args:
            state: the current LowState (orientation and joint angles are used).
            position: initial trunk position in the world, m (default: above the origin at the
                height the joint angles stand it, feet on z = 0; see :func:`standing_position`).
                The estimator starts here.
        """
        state.validate()
        pos = standing_position(state) if position is None else np.asarray(position, float)
        self._core.reset(np.asarray(state.quaternion, float), np.asarray(state.q, float), pos)
        self._solve_ms.clear()

    def step(
        self, state: LowState, command: Command, base: Optional[BaseState] = None
    ) -> MotorCommand:
        """One control tick (0.002 s). Returns the 12 motor commands.

        Raises :class:`~proprio_safe.errors.InputError` (a ValueError) naming the field when an
        input is missing, mis-shaped or not finite (the command is checked by the core); never
        returns a non-finite command.
        """
        if base is None and self._on_truth:
            raise InputError("base: state_source is 'truth' but no base state was supplied")
        # the core reads the LowState, command and base fields by attribute and returns the
        # time of a solve finished in this tick, so the tick builds no array, tuple or dict here
        tau, q, dq, kp, kd, solve_s = self._core.step(
            state, command, base if self._on_truth else None
        )
        if solve_s is not None:
            self._solve_ms.append(1e3 * solve_s)
        return MotorCommand(tau, q, dq, kp, kd, servo_modes())

    def scheduled_swing(self) -> tuple[bool, bool, bool, bool]:
        """The legs (order FR, FL, RR, RL) the estimator was told the controller swung in the last
        :meth:`step`. Record them beside the LowStates: :func:`proprio_safe.estimation.replay`
        needs them to reproduce the online estimates."""
        fr, fl, rr, rl = self._core.scheduled_swing()
        return (bool(fr), bool(fl), bool(rr), bool(rl))

    def solve_times_ms(self) -> list[float]:
        """Wall times of the MPC solves since reset, ms: the last :data:`SOLVE_TIMES_KEPT` of
        them (about half an hour of walking), so a long onboard run keeps constant memory."""
        return list(self._solve_ms)

    def map_arrays(self) -> dict[str, Any]:
        """The estimator's terrain map window: ``heights`` (ny, nx) m with NaN where unknown,
        ``confidence``, ``known``, lower-left corner ``x0``, ``y0`` (m) and ``resolution`` (m);
        cell (r, c) has its centre at (x0 + (c + 0.5) res, y0 + (r + 0.5) res); ``drop`` (ny, nx)
        bool: cells a foot found without ground (drops never mapped, a distinct state)."""
        return dict(self._core.map_arrays())

    def status(self) -> _core.Status:
        """Diagnostics of the last tick, read by attribute (``status.estimate_position``;
        ``status.to_dict()`` for logs): state source, base estimate, plane, MPC counters;
        among them the MPC execution (``mpc_execution``, ``mpc_latency_ticks``), problems built
        (``mpc_problems``) and superseded unsolved (``mpc_dropped_problems``), ticks on a
        fallback (``mpc_fallback_count``; ``mpc_fallback`` of this tick: None, "last_good" or
        "equal_load") and past the horizon (``mpc_stale_count``), the applied horizon step
        (``mpc_applied_step``), the applied solution's age (``mpc_solution_age_s``, s) and the
        time the tick waited for the solver thread (``mpc_wait_time_s``, s)."""
        return self._core.status()
