"""Offline estimation: replay a recorded LowState stream through the controller's own
estimation pipeline (contact fusion, coupled Kalman filter, terrain map, support plane).

The same Rust code runs online inside :class:`~proprio_safe.controller.Controller`, so a replay
of a run's LowStates reproduces the online estimates exactly (same configuration, same start).
"""

from __future__ import annotations

from typing import Any, Iterable, Optional, Sequence

import numpy as np

from . import _core
from .config import ControllerConfig
from .errors import InputError
from .lowlevel import LowState

#: The LowState fields ``_core.Proprioception.step`` takes, in its argument order.
_SENSOR_FIELDS = ("quaternion", "gyroscope", "accelerometer", "q", "dq", "foot_force")


class Proprioception:
    """The estimation pipeline of one tick, without the controller.

    Args:
        config: its ``estimator`` and ``contact`` sections are used (defaults: the paper's).
    """

    def __init__(self, config: Optional[ControllerConfig] = None) -> None:
        self.config = (config or ControllerConfig()).validate()
        self._core = _core.Proprioception(self.config.to_dict())

    def reset(self, state: LowState, position: np.ndarray) -> None:
        """Starts at trunk ``position`` (world, m), the robot standing on its four feet."""
        state.validate()
        self._core.reset(
            np.asarray(state.quaternion, float),
            np.asarray(state.q, float),
            np.asarray(position, float),
        )

    def step(
        self, state: LowState, scheduled_swing: Optional[Sequence[bool]] = None
    ) -> _core.Estimate:
        """One 0.002 s tick; returns the estimate, read by attribute (``position``,
        ``velocity``: world, m and m/s; ``foot_pos_world`` (4, 3), world, m;
        ``contact_prob``, ``contact``; the support plane ``plane_normal``, ``plane_d`` with
        ``n . p + d = 0``; ``plane_cells``, ...; ``to_dict()`` for logs).

        Args:
            state: the LowState of the tick.
            scheduled_swing: the 4 legs (FR, FL, RR, RL) the controller swung in this tick
                (:meth:`proprio_safe.controller.Controller.scheduled_swing`); a swinging leg
                gives no leg odometry. None: unknown, no leg is taken as swinging.
        """
        swing = None
        if scheduled_swing is not None:
            swing = [bool(v) for v in np.asarray(scheduled_swing).reshape(-1)]
            if len(swing) != 4:
                raise InputError(
                    f"scheduled_swing: {len(swing)} values (expected 4, leg order FR, FL, RR, RL)"
                )
        quat, gyro, accel, q, dq, force = (
            np.asarray(getattr(state, name), float) for name in _SENSOR_FIELDS
        )
        return self._core.step(quat, gyro, accel, q, dq, force, swing)

    def map_arrays(self) -> dict[str, Any]:
        """The terrain map window (see :meth:`proprio_safe.controller.Controller.map_arrays`)."""
        return dict(self._core.map_arrays())


def replay(
    states: Iterable[LowState],
    position: np.ndarray,
    config: Optional[ControllerConfig] = None,
    scheduled_swing: Optional[Iterable[Sequence[bool]]] = None,
) -> dict[str, np.ndarray]:
    """Runs the estimation pipeline over a recorded LowState stream.

    Args:
        states: the LowStates in order, one per 0.002 s tick; the first is used for the reset
            and every state (the first included) is then stepped, as the controller does.
        position: trunk position at the first state, world, m.
        config: the configuration the recording was made with.
        scheduled_swing: per state, the controller's swinging legs of that tick
            (:meth:`proprio_safe.controller.Controller.scheduled_swing`), as recorded; with them
            the replay equals the online estimates. None: unknown (a stream without them).

    Returns:
        Arrays over ticks: ``position`` (T, 3), ``velocity`` (T, 3), ``foot_pos_world``
        (T, 4, 3), ``contact_prob`` (T, 4), ``contact`` (T, 4), ``plane_normal`` (T, 3),
        ``plane_d`` (T,), and ``map`` (the final map window, see :meth:`Proprioception.map_arrays`).
    """
    it = iter(states)
    try:
        first = next(it)
    except StopIteration:
        raise ValueError("states: the stream is empty (expected at least one LowState)") from None
    pipe = Proprioception(config)
    pipe.reset(first, position)
    keys = ("position", "velocity", "foot_pos_world", "contact_prob", "contact", "plane_normal")
    out: dict[str, list] = {k: [] for k in keys}
    out["plane_d"] = []
    swings = iter(scheduled_swing) if scheduled_swing is not None else None
    for k, state in enumerate(_chain(first, it)):
        swing = None
        if swings is not None:
            swing = next(swings, None)
            if swing is None:
                raise InputError(
                    f"scheduled_swing: ends at tick {k} (expected one entry per state)"
                )
        est = pipe.step(state, swing)
        for key in keys:
            out[key].append(getattr(est, key))
        out["plane_d"].append(est.plane_d)
    arrays: dict[str, Any] = {k: np.asarray(v) for k, v in out.items()}
    arrays["map"] = pipe.map_arrays()
    return arrays


def _chain(first: LowState, rest: Iterable[LowState]) -> Iterable[LowState]:
    yield first
    yield from rest
