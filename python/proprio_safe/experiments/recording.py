"""Recorded walks for the estimation experiments: one LowState stream plus the simulator's ground
truth, and its offline replay through the estimation pipeline with map snapshots.

Recording once and replaying several estimator variants on the SAME stream (paper Sec. V-A/B/C)
makes the comparison between variants exact: they see identical sensor readings. The truth is
kept beside the stream and only used to score.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ..config import ControllerConfig
from ..controller import Command, Controller
from ..estimation import Proprioception
from ..lowlevel import LowState
from ..sim import Go1Sim, SensorConfig
from ..sim.scene import Scene, load_scene
from .metrics import MapArchive
from .walk import scene_base_state

#: Ticks between two map snapshots during a replay (0.5 s): the map window scrolls with the
#: robot, so a long walk is scored from the union of the snapshots.
SNAPSHOT_EVERY = 250
#: Ticks between two fall checks while recording (a fall is found within 10 ms).
FALL_CHECK_EVERY = 5


@dataclass
class Recording:
    """One walk: the LowStates in order (one per control tick) and the truth at each of them.

    Attributes:
        scene: the scene walked on.
        states: the LowStates, ``states[k]`` read at time ``t[k]``.
        start: trunk position at ``states[0]``, world, m (the estimators start here).
        dt: control period, s.
        t: time of each state, s, (T,).
        base_pos: true trunk origin, world, m, (T, 3).
        base_quat: true trunk orientation (w, x, y, z), (T, 4).
        base_vel: true trunk velocity, world, m/s, (T, 3).
        foot_pos: true foot sphere centres, world, m, (T, 4, 3).
        foot_contact: true foot-terrain contact (MuJoCo), (T, 4) bool.
        pseudo_contact: the sensor model suppressed the force reading, (T, 4) bool.
        foot_force: the foot-force readings the estimators saw, sensor units, (T, 4).
        scheduled_swing: the legs the controller swung at each state (what its estimator was
            told, replayed with the stream), (T, 4) bool.
        fell: whether the walk ended with a fall.
        seed: the seed of the sensor noise.
        state_source: where the controller took its base state from while recording.
    """

    scene: Scene
    states: list[LowState]
    start: np.ndarray
    dt: float
    t: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_vel: np.ndarray
    foot_pos: np.ndarray
    foot_contact: np.ndarray
    pseudo_contact: np.ndarray
    foot_force: np.ndarray
    scheduled_swing: np.ndarray
    fell: bool
    seed: int
    state_source: str


def record_walk(
    scene: str | Scene,
    command: Command,
    seconds: float,
    *,
    seed: int = 0,
    config: Optional[ControllerConfig] = None,
    sensors: Optional[SensorConfig] = None,
) -> Recording:
    """Walks the controller in MuJoCo under a constant ``command`` and records the stream.

    Args:
        scene: scene name, TOML path or :class:`Scene`.
        command: the constant command.
        seconds: simulated duration, s (the recording stops early at a fall).
        seed: seed of the sensor noise (and pseudo-contact draws).
        config: controller configuration; with ``state_source="truth"`` the controller walks on
            the true base state, so every estimator replayed later sees the same motion whatever
            its own errors (the estimators themselves never see the truth).
        sensors: the sensor model (default :class:`SensorConfig`), e.g. with pseudo-contacts.
    """
    scene_obj = scene if isinstance(scene, Scene) else load_scene(scene)
    cfg = (config or ControllerConfig()).validate()
    command.validate()
    sim = Go1Sim(scene_obj, seed=seed, sensors=sensors)
    state = sim.reset()
    truth = sim.truth()
    controller = Controller(cfg)
    controller.reset(state, position=truth.base_pos)
    use_truth = cfg.state_source == "truth"
    n_ticks = int(round(seconds / sim.control_dt))
    states: list[LowState] = []
    rows: dict[str, list[Any]] = {k: [] for k in (
        "t", "base_pos", "base_quat", "base_vel", "foot_pos", "foot_contact", "pseudo_contact",
        "scheduled_swing",
    )}
    fell = False
    for tick in range(n_ticks):
        states.append(state)
        rows["t"].append(truth.time_s)
        rows["base_pos"].append(truth.base_pos)
        rows["base_quat"].append(truth.base_quat)
        rows["base_vel"].append(truth.base_lin_vel_world)
        rows["foot_pos"].append(truth.foot_pos_world)
        rows["foot_contact"].append(truth.foot_contact)
        rows["pseudo_contact"].append(truth.pseudo_contact)
        base = scene_base_state(scene_obj, truth) if use_truth else None
        state = sim.step(controller.step(state, command, base))
        rows["scheduled_swing"].append(controller.scheduled_swing())
        truth = sim.truth()
        if tick % FALL_CHECK_EVERY == 0 and sim.fell():
            fell = True
            break
    arr = {k: np.asarray(v) for k, v in rows.items()}
    return Recording(
        scene=scene_obj,
        states=states,
        start=arr["base_pos"][0].copy(),
        dt=sim.control_dt,
        t=arr["t"],
        base_pos=arr["base_pos"],
        base_quat=arr["base_quat"],
        base_vel=arr["base_vel"],
        foot_pos=arr["foot_pos"],
        foot_contact=arr["foot_contact"].astype(bool),
        pseudo_contact=arr["pseudo_contact"].astype(bool),
        foot_force=np.asarray([s.foot_force for s in states]),
        scheduled_swing=arr["scheduled_swing"].astype(bool).reshape(-1, 4),
        fell=fell,
        seed=seed,
        state_source=cfg.state_source,
    )


@dataclass
class Replay:
    """The estimates of one estimator variant over a recording.

    Attributes:
        position: trunk position, world, m, (T, 3).
        velocity: trunk velocity, world, m/s, (T, 3).
        contact_prob: P(c) per leg, (T, 4).
        contact: contact decision per leg, (T, 4) bool.
        plane_normal: support plane unit normal, (T, 3).
        plane_d: support plane offset (``n . p + d = 0``), m, (T,).
        maps: every map cell seen in the snapshots (last known height), estimator frame.
        final_map: the last map window (``Proprioception.map_arrays()``).
    """

    position: np.ndarray
    velocity: np.ndarray
    contact_prob: np.ndarray
    contact: np.ndarray
    plane_normal: np.ndarray
    plane_d: np.ndarray
    maps: MapArchive
    final_map: dict[str, Any]

    def plane_height_at(self, ticks: slice, xy: np.ndarray) -> np.ndarray:
        """Height (m) of the support plane of each tick in ``ticks`` at the matching row of
        ``xy`` (m): z = -(n_x x + n_y y + d) / n_z."""
        n, d = self.plane_normal[ticks], self.plane_d[ticks]
        return -(n[:, 0] * xy[:, 0] + n[:, 1] * xy[:, 1] + d) / n[:, 2]


def replay_recording(
    recording: Recording,
    config: Optional[ControllerConfig] = None,
    *,
    snapshot_every: int = SNAPSHOT_EVERY,
) -> Replay:
    """Runs the estimation pipeline of ``config`` over the recorded stream (as
    :func:`proprio_safe.estimation.replay` does) and archives the map every ``snapshot_every``
    ticks and at the end."""
    if not recording.states:
        raise ValueError("recording.states: the stream is empty (expected at least one LowState)")
    if snapshot_every < 1:
        raise ValueError(f"snapshot_every: {snapshot_every!r} (expected an integer >= 1)")
    pipe = Proprioception(config)
    pipe.reset(recording.states[0], recording.start)
    keys = ("position", "velocity", "contact_prob", "contact", "plane_normal", "plane_d")
    out: dict[str, list[Any]] = {k: [] for k in keys}
    archive = MapArchive()
    for k, state in enumerate(recording.states):
        est = pipe.step(state, recording.scheduled_swing[k])
        for key in keys:
            out[key].append(getattr(est, key))
        if k % snapshot_every == snapshot_every - 1:
            archive.add(pipe.map_arrays())
    final = pipe.map_arrays()
    archive.add(final)
    a = {k: np.asarray(v) for k, v in out.items()}
    return Replay(
        position=a["position"],
        velocity=a["velocity"],
        contact_prob=a["contact_prob"],
        contact=a["contact"].astype(bool),
        plane_normal=a["plane_normal"],
        plane_d=a["plane_d"].astype(float),
        maps=archive,
        final_map=final,
    )
