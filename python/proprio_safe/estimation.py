"""Offline estimation: replay a recorded LowState stream through the controller's own
estimation pipeline (contact fusion, coupled Kalman filter, terrain map, support plane).

The same Rust code runs online inside :class:`~proprio_safe.controller.Controller`, so a replay
of a run's LowStates reproduces the online estimates exactly (same configuration, same start).
"""

from __future__ import annotations

from typing import Any, Iterable, Optional

import numpy as np

from . import _core
from .config import ControllerConfig
from .lowlevel import LowState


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

    def step(self, state: LowState) -> dict[str, Any]:
        """One 0.002 s tick; returns position and velocity (world, m and m/s), foot positions
        (world, m), contact probabilities and decisions, the support plane (unit normal and
        offset d, ``n . p + d = 0``) and the number of map cells the plane used."""
        return dict(
            self._core.step(
                np.asarray(state.quaternion, float),
                np.asarray(state.gyroscope, float),
                np.asarray(state.accelerometer, float),
                np.asarray(state.q, float),
                np.asarray(state.dq, float),
                np.asarray(state.foot_force, float),
            )
        )

    def map_arrays(self) -> dict[str, Any]:
        """The terrain map window (see :meth:`proprio_safe.controller.Controller.map_arrays`)."""
        return dict(self._core.map_arrays())


def replay(
    states: Iterable[LowState],
    position: np.ndarray,
    config: Optional[ControllerConfig] = None,
) -> dict[str, np.ndarray]:
    """Runs the estimation pipeline over a recorded LowState stream.

    Args:
        states: the LowStates in order, one per 0.002 s tick; the first is used for the reset
            and every state (the first included) is then stepped, as the controller does.
        position: trunk position at the first state, world, m.
        config: the configuration the recording was made with.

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
    for state in _chain(first, it):
        est = pipe.step(state)
        for k in keys:
            out[k].append(est[k])
        out["plane_d"].append(est["plane_d"])
    arrays = {k: np.asarray(v) for k, v in out.items()}
    arrays["map"] = pipe.map_arrays()
    return arrays


def _chain(first: LowState, rest: Iterable[LowState]) -> Iterable[LowState]:
    yield first
    yield from rest
