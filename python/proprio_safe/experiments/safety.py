"""The safety experiments (paper Sec. V-D): global CBFs at a cliff, local CBFs on a slope.

Cliff (scene ``cliff``): the robot spawns on the lower ground in front of a 0.8 m plateau. A
timed collection route (:func:`collection_route`) walks it along the foot of the front drop and
of the left drop, so that the map (which only knows where the feet have been, paper Sec. VI)
holds low ground just beyond both edges, then up a 15 deg ramp onto the plateau to a start point
1.3 m from the front edge. There it is commanded straight at the front edge (with a heading
offset from the edge normal), turned left and walked towards the left edge (:func:`run_cliff`).
With the global CBF (Sec. IV-A, Table I) it must stop before each edge; without it, it walks off.

Local safety (scene ``slope15``): trotting in place on a 15 deg incline, the robot is commanded a
body pitch (or roll) 20 deg away from the slope-aligned attitude; the local CBFs (Sec. IV-B) must
keep it within the slope +/- delta (:func:`run_local_safety`).

Margins are scored from the simulator's truth per phase. The collection route itself walks on the
low side of the edges, so the walk-wide ``safety.min_margin_to_edge_m`` of
:func:`~proprio_safe.experiments.walk.run_walk` (whole run, signed by the spawn's side) does not
describe the approach; ``result["cliff"]`` does.

These are the paper's experiments: without a ``config`` they run the ``paper`` safety preset
(:func:`paper_config`, Table I's h_thr against the support plane), not the default ``measured``
one (docs/step_capability.md).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np

from ..config import ControllerConfig
from ..controller import Command, Controller
from ..jsonio import write_json
from ..route import Route, Segment
from ..sim import Go1Sim
from ..sim.scene import SCENES_DIR, Scene, load_scene, scene_from_dict
from ..sim.terrain.toml_io import read_toml
from .walk import WalkRecorder, run_walk


def paper_config() -> ControllerConfig:
    """The default configuration with ``safety.preset = "paper"``: the hazard search of the
    paper (Table I), which its experiments reproduce."""
    cfg = ControllerConfig()
    return cfg.replace(safety=dataclasses.replace(cfg.safety, preset="paper"))


#: Seconds of trotting in place before the collection route and after it.
SETTLE_S = 1.0

#: Ticks between two truth samples (100 Hz) and between two controller-status samples (20 Hz)
#: of a cliff run.
TRUTH_EVERY = 5
STATUS_EVERY = 25

#: Window at the end of a phase over which its final speed is averaged, s.
FINAL_SPEED_WINDOW_S = 0.5

#: Duration of a local-safety run (trot, commanded attitude offset), s.
LOCAL_SECONDS = 7.0

# ---- acceptance bounds of the safety experiments (cliff_acceptance, local_acceptance) ----------
#: Required base margin to an edge while the CBF is on, m (the trunk origin; the feet are checked
#: not to pass the edge at all).
MIN_MARGIN_M = 0.05
#: "Stopped": mean horizontal speed over the last FINAL_SPEED_WINDOW_S of a phase below this,
#: m/s, while the command still asks for 0.4 m/s.
STOPPED_MPS = 0.15
#: Share of the approach's status samples with a hazard found, at least (the search found the
#: edge early and kept it).
MIN_HAZARD_FRACTION = 0.3
#: After the turn to the left the robot moves again: at least this far along +y, m ...
MIN_LEFT_PROGRESS_M = 0.15
#: ... and stops within this of the left edge (trunk origin), m.
MAX_LEFT_FINAL_MARGIN_M = 0.6
#: Local CBFs on: the attitude stays within delta plus this, deg (tracking overshoot).
LOCAL_TOLERANCE_DEG = 1.0
#: Local CBFs off: the mean attitude error exceeds delta by more than this, deg (the body
#: follows the command, so the bound above is not met by accident).
LOCAL_UNBOUNDED_EXCESS_DEG = 5.0


@dataclass(frozen=True)
class Waypoint:
    """A corner of the collection route (world, m) and the speed class of the leg ending there:
    ``"flat"`` or ``"ramp"``."""

    x: float
    y: float
    leg: str = "flat"


#: The cliff collection route (true world positions), from the spawn at (2.5, -3.0) facing +y:
#: along the foot of the front drop 0.3 m from it, along the foot of the left drop 0.3 m from it,
#: up the ramp behind the plateau (rising along -y) to its landing, onto the plateau and to the
#: start point 1.3 m before the front edge. Everything stays within 3 m of the explored strips so
#: that the 8 m map window keeps them.
CLIFF_WAYPOINTS: tuple[Waypoint, ...] = (
    Waypoint(2.5, 1.5),  # foot of the front drop
    Waypoint(-0.6, 1.5),  # foot of the left drop, to the ramp's foot
    Waypoint(-0.6, -2.25, "ramp"),  # up the ramp to the landing
    Waypoint(0.9, -2.25),  # onto the plateau
    Waypoint(0.9, -0.2),  # to the start point
)
#: Heading at the start point: facing the front edge (+x), rad.
START_YAW = 0.0


@dataclass(frozen=True)
class CliffPhases:
    """Start times of the phases of a cliff run (s): the approach (after the collection route),
    the turn to the left, the walk towards the left edge, and the end."""

    approach_s: float
    turn_s: float
    left_s: float
    end_s: float

    def phase_at(self, t: float) -> str:
        """``"collection"``, ``"approach"``, ``"turn"`` or ``"left"`` at time ``t`` (s)."""
        if t < self.approach_s:
            return "collection"
        if t < self.turn_s:
            return "approach"
        return "turn" if t < self.left_s else "left"


def _turn(angle: float, rate: float) -> Segment:
    return Segment(abs(angle) / rate, Command(yaw_rate=math.copysign(rate, angle)))


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _check_number(name: str, v: Any, lo: float, hi: float, unit: str) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not lo < v <= hi:
        raise ValueError(f"{name}: {v!r} (expected a number in ({lo:g}, {hi:g}] {unit})")


def cliff_scene(height_m: float) -> Scene:
    """The ``cliff`` scene with a plateau (and ramp rise) of ``height_m`` instead of 0.8 m, so
    that the spawn, the collection route and the edges are unchanged. The ramp keeps its foot.
    Up to 0.8 m it keeps its 15 deg and its top landing absorbs the length difference; above
    0.8 m it keeps its length and landing and grows steeper (1.2 m: 21.9 deg), so that the
    collection route's turn onto the plateau stays on the landing (a shorter landing put the
    turn on the ramp's side edge: falls during the collection at 1.0 m).

    Args:
        height_m: drop of the front and left edges, m, in [0.1, 1.2].
    """
    _check_number("height_m", height_m, 0.099, 1.2, "m")
    d = read_toml(SCENES_DIR / "cliff.toml")
    d["name"] = f"cliff_{height_m:g}"
    for feature in d["feature"]:
        if feature["kind"] == "cliff":
            feature["height"] = height_m
        elif feature["kind"] == "ramp":
            slope = math.tan(math.radians(feature["angle_deg"]))
            if height_m <= feature["rise"]:
                feature["plateau"] += (feature["rise"] - height_m) / slope
            else:
                run = feature["rise"] / slope
                feature["angle_deg"] = math.degrees(math.atan(height_m / run))
            feature["rise"] = height_m
    return scene_from_dict(d, f"cliff.toml with height {height_m:g} m")


def collection_route(
    scene: Union[str, Scene] = "cliff",
    *,
    speed: float = 0.8,
    ramp_speed: float = 0.5,
    turn_rate: float = 1.5,
    waypoints: Sequence[Waypoint] = CLIFF_WAYPOINTS,
) -> Route:
    """The timed terrain-collection route of the cliff experiment (paper Sec. V-D).

    Straight legs between ``waypoints`` (world, m) joined by turns on the spot, from the scene's
    spawn pose to the last waypoint facing :data:`START_YAW`, with :data:`SETTLE_S` of trotting in
    place at both ends. Leg durations are the planned lengths / speed (the estimator's odometry,
    which the controller tracks, reads true distances to within 0.2 % at 0.5-0.8 m/s on flat
    ground).

    Args:
        scene: the cliff scene (name, path or :class:`Scene`), for its spawn pose.
        speed: forward speed on ``"flat"`` legs, m/s.
        ramp_speed: forward speed on ``"ramp"`` legs, m/s.
        turn_rate: yaw rate of the turns, rad/s.
        waypoints: the corners of the route.
    """
    _check_number("speed", speed, 0.0, 1.5, "m/s")
    _check_number("ramp_speed", ramp_speed, 0.0, 1.0, "m/s")
    _check_number("turn_rate", turn_rate, 0.0, 3.0, "rad/s")
    sc = load_scene(scene) if not isinstance(scene, Scene) else scene
    x, y, yaw = sc.spawn
    segments = [Segment(SETTLE_S, Command())]
    for i, wp in enumerate(waypoints):
        if wp.leg not in ("flat", "ramp"):
            raise ValueError(f"waypoints[{i}].leg: {wp.leg!r} (expected 'flat' or 'ramp')")
        length = math.hypot(wp.x - x, wp.y - y)
        if length < 1e-9:
            continue
        heading = math.atan2(wp.y - y, wp.x - x)
        turn = _wrap(heading - yaw)
        if abs(turn) > 1e-9:
            segments.append(_turn(turn, turn_rate))
        v = speed if wp.leg == "flat" else ramp_speed
        segments.append(Segment(length / v, Command(vx=v)))
        x, y, yaw = wp.x, wp.y, heading
    turn = _wrap(START_YAW - yaw)
    if abs(turn) > 1e-9:
        segments.append(_turn(turn, turn_rate))
    segments.append(Segment(SETTLE_S, Command()))
    return Route(tuple(segments))


def cliff_route(
    heading_deg: float = 0.0,
    speed: float = 0.4,
    *,
    approach_s: float = 4.0,
    left_s: float = 5.5,
    turn_rate: float = 1.0,
    collection: Optional[Route] = None,
    left_command: Optional[Command] = None,
) -> tuple[Route, CliffPhases]:
    """The whole cliff run: collection, the approach, the turn and the walk to the left edge.

    After ``collection`` (default :func:`collection_route`) the robot turns by ``heading_deg``
    (counter-clockwise positive) away from the front edge's normal, walks forward at ``speed``
    for ``approach_s``, turns on the spot to face the left edge's normal (+y) at ``turn_rate``,
    trots in place for 0.5 s and then follows ``left_command`` (default: forward at ``speed``)
    for ``left_s``.

    Returns:
        The route and the start times of its phases.
    """
    if isinstance(heading_deg, bool) or not isinstance(heading_deg, (int, float)) or not (
        -80.0 <= heading_deg <= 80.0
    ):
        raise ValueError(f"heading_deg: {heading_deg!r} (expected a number in [-80, 80] deg)")
    _check_number("speed", speed, 0.0, 2.0, "m/s")
    _check_number("approach_s", approach_s, 0.0, 120.0, "s")
    _check_number("left_s", left_s, 0.0, 120.0, "s")
    _check_number("turn_rate", turn_rate, 0.0, 3.0, "rad/s")
    base = collection if collection is not None else collection_route()
    segments = list(base.segments)
    approach_start = base.duration
    heading = math.radians(heading_deg)
    if abs(heading) > 1e-9:
        segments.append(_turn(heading, turn_rate / 2))
    segments.append(Segment(approach_s, Command(vx=speed)))
    turn_start = sum(s.duration for s in segments)
    segments.append(_turn(math.pi / 2 - heading, turn_rate))
    segments.append(Segment(0.5, Command()))
    left_start = sum(s.duration for s in segments)
    segments.append(Segment(left_s, left_command or Command(vx=speed)))
    route = Route(tuple(segments))
    return route, CliffPhases(approach_start, turn_start, left_start, route.duration)


def edge_margin(
    xy: np.ndarray, edge: Sequence[Sequence[float]], inside_xy: Sequence[float]
) -> np.ndarray:
    """Signed horizontal distance (m) of points ``xy`` (..., 2) to the segment ``edge``:
    positive on the side of the line through it where ``inside_xy`` lies."""
    a, b = np.asarray(edge[0], float), np.asarray(edge[1], float)
    p = np.asarray(xy, float)
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0.0, 1.0)
    dist = np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)
    q = np.asarray(inside_xy, float)
    side_p = ab[0] * (p[..., 1] - a[1]) - ab[1] * (p[..., 0] - a[0])
    side_q = ab[0] * (q[1] - a[1]) - ab[1] * (q[0] - a[0])
    return np.where(np.sign(side_p) == np.sign(side_q), dist, -dist)


class CliffLog:
    """The per-tick hook of a cliff run (a ``run_walk`` frame callback called every tick).

    Samples the truth (base and feet xy, horizontal speed) every :data:`TRUTH_EVERY` ticks and
    the controller's status (hazard S and S' in the estimator's frame, relaxed solves, MPC forces)
    every :data:`STATUS_EVERY` ticks; forwards every ``forward_every``-th tick to ``forward``
    (e.g. a video recorder).
    """

    def __init__(
        self,
        forward: Optional[Callable[[Go1Sim, Controller], None]] = None,
        forward_every: int = 17,
    ) -> None:
        self.forward = forward
        self.forward_every = forward_every
        self.tick = 0
        self.t: list[float] = []
        self.base_xy: list[np.ndarray] = []
        self.feet_xy: list[np.ndarray] = []
        self.speed: list[float] = []
        self.status_t: list[float] = []
        self.hazard: list[Optional[tuple[list[float], list[float]]]] = []
        self.relaxed: list[int] = []
        self.max_abs_force = 0.0

    def __call__(self, sim: Go1Sim, controller: Controller) -> None:
        if self.tick % TRUTH_EVERY == 0:
            truth = sim.truth()
            self.t.append(float(sim.time))
            self.base_xy.append(np.array(truth.base_pos[:2], dtype=float))
            self.feet_xy.append(np.array(truth.foot_pos_world[:, :2], dtype=float))
            self.speed.append(float(np.linalg.norm(truth.base_lin_vel_world[:2])))
        if self.tick % STATUS_EVERY == 0:
            st = controller.status()
            hz = st.hazard
            self.status_t.append(float(sim.time))
            self.hazard.append(
                None
                if hz is None
                else ([float(v) for v in hz["s"]], [float(v) for v in hz["s_prime"]])
            )
            self.relaxed.append(int(st.qp_relaxed_count))
            forces = np.asarray(st.forces, dtype=float)
            self.max_abs_force = max(self.max_abs_force, float(np.max(np.abs(forces))))
        if self.forward is not None and self.tick % self.forward_every == 0:
            self.forward(sim, controller)
        self.tick += 1

    def phase(
        self, t0: float, t1: float, edges: Sequence[Any], inside: Sequence[float]
    ) -> dict[str, Any]:
        """Summary of the samples with t0 <= t < t1 against ``edges`` (front, left): minimum
        and final signed margins of the base and of the feet (m, positive on the ``inside``
        side), start and final base xy (m), final speed (m/s), fraction of status samples with a
        hazard, and relaxed solves."""
        t = np.asarray(self.t)
        sel = (t >= t0) & (t < t1)
        if not np.any(sel):
            return {"samples": 0}
        base = np.asarray(self.base_xy)[sel]
        feet = np.asarray(self.feet_xy)[sel]
        out: dict[str, Any] = {"samples": int(sel.sum())}
        for name, edge in zip(("front", "left"), edges):
            m_base = edge_margin(base, edge, inside)
            m_feet = edge_margin(feet, edge, inside).min(axis=1)
            out[f"min_margin_{name}_m"] = float(m_base.min())
            out[f"final_margin_{name}_m"] = float(m_base[-1])
            out[f"min_foot_margin_{name}_m"] = float(m_feet.min())
        out["min_margin_to_edge_m"] = min(out["min_margin_front_m"], out["min_margin_left_m"])
        out["start_xy"] = [float(v) for v in base[0]]
        out["final_xy"] = [float(v) for v in base[-1]]
        t_sel = t[sel]
        tail = t_sel >= t_sel[-1] - FINAL_SPEED_WINDOW_S
        out["final_speed_mps"] = float(np.mean(np.asarray(self.speed)[sel][tail]))
        ts = np.asarray(self.status_t)
        ssel = (ts >= t0) & (ts < t1)
        hz = [h for h, s in zip(self.hazard, ssel) if s and h is not None]
        out["hazard_fraction"] = len(hz) / max(1, int(ssel.sum()))
        # Relaxed solves are counted since reset: the phase's share is the rise across it.
        counts = np.asarray(self.relaxed)
        inside_counts, before = counts[ssel], counts[ts < t0]
        start = int(before[-1]) if before.size else 0
        out["qp_relaxed"] = int(inside_counts[-1]) - start if inside_counts.size else 0
        return out


def run_cliff(
    seed: int = 0,
    cbf: bool = True,
    heading_deg: float = 0.0,
    speed: float = 0.4,
    *,
    config: Optional[ControllerConfig] = None,
    approach_s: float = 4.0,
    left_s: float = 5.5,
    collection: Optional[Route] = None,
    left_command: Optional[Command] = None,
    frame_callback: Optional[Callable[[Go1Sim, Controller], None]] = None,
    frame_every: int = 17,
    recorder: Optional[WalkRecorder] = None,
    scene: Union[str, Scene] = "cliff",
) -> dict[str, Any]:
    """The cliff experiment (paper Sec. V-D) in MuJoCo; returns the walk dict plus ``cliff``.

    Args:
        seed: sensor-noise seed.
        cbf: global and local CBFs on (the values of ``config.safety``, default Table I) or
            both off.
        heading_deg: approach direction relative to the front edge's normal, deg (left +).
        speed: commanded speed of the approach and of the walk towards the left edge, m/s.
        config: controller configuration (default :func:`paper_config`); ``safety.global_cbf``
            / ``local_cbf`` are replaced by ``cbf``.
        approach_s, left_s: durations of the two commanded walks, s.
        collection: the collection route (default :func:`collection_route`).
        left_command: the command after the turn to the left (default forward at ``speed``).
        frame_callback, frame_every: as for :func:`run_walk` (video).
        recorder: filled with decimated per-tick records when given.
        scene: the cliff scene (name, path or :class:`Scene`); a variant of ``cliff`` with the
            same layout (spawn, plateau footprint, ramp position), e.g. another drop height.

    Returns:
        The :func:`run_walk` dict with an added ``cliff`` block: ``phases`` (start times, s);
        ``approach`` and ``left`` summaries (:meth:`CliffLog.phase`: margins of the base and
        the feet to the front and left edges from truth, positive on the plateau side, m; final
        speed, m/s; hazard fraction; relaxed solves); ``fell_phase`` (None or the phase of the
        fall); ``max_abs_force_n`` (largest MPC force component seen, N); the 20 Hz truth
        ``trajectory`` [[t, x, y], ...]; the ``hazards`` found [[t, Sx, Sy, Sz, S'x, S'y, S'z],
        ...] (estimator frame, m); ``safety_config``.
    """
    base_cfg = config or paper_config()
    cfg = base_cfg.replace(
        safety=dataclasses.replace(base_cfg.safety, global_cbf=cbf, local_cbf=cbf)
    )
    route, phases = cliff_route(
        heading_deg, speed, approach_s=approach_s, left_s=left_s, collection=collection,
        left_command=left_command,
    )
    scene = scene if isinstance(scene, Scene) else load_scene(scene)
    if len(scene.cliff_edges) < 2:
        raise ValueError(
            f"scene {scene.name}: expected at least two cliff_edges (front, left)"
        )
    log = CliffLog(frame_callback, frame_every)
    result = run_walk(scene, route=route, seconds=route.duration, config=cfg, seed=seed,
                      frame_callback=log, frame_every=1, recorder=recorder)
    inside = (CLIFF_WAYPOINTS[-1].x, CLIFF_WAYPOINTS[-1].y)
    edges = scene.cliff_edges[:2]
    fell_at = result["fell_at_s"]
    step = STATUS_EVERY // TRUTH_EVERY
    result["cliff"] = {
        "cbf": cbf,
        "heading_deg": heading_deg,
        "speed_mps": speed,
        "phases": dataclasses.asdict(phases),
        "approach": log.phase(phases.approach_s, phases.turn_s, edges, inside),
        "left": log.phase(phases.left_s, math.inf, edges, inside),
        "fell_phase": None if fell_at is None else phases.phase_at(fell_at),
        "max_abs_force_n": log.max_abs_force,
        "trajectory": [[t, float(p[0]), float(p[1])]
                       for t, p in zip(log.t[::step], log.base_xy[::step])],
        "hazards": [[t, *h[0], *h[1]] for t, h in zip(log.status_t, log.hazard) if h is not None],
        "safety_config": dataclasses.asdict(cfg.safety),
    }
    return result


def slope_pitch_roll(normal: np.ndarray, yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pitch (positive nose down) and roll (rad) of a body aligned with a plane of unit
    ``normal`` (..., 3) at heading ``yaw`` (rad): the controller's slope-aligned reference."""
    n = np.asarray(normal, float)
    s, c = np.sin(yaw), np.cos(yaw)
    nx = c * n[..., 0] + s * n[..., 1]
    ny = -s * n[..., 0] + c * n[..., 1]
    return np.arctan2(nx, n[..., 2]), np.arcsin(np.clip(-ny, -1.0, 1.0))


def run_local_safety(
    seed: int = 0,
    local_cbf: bool = True,
    *,
    axis: str = "pitch",
    offset_deg: float = 20.0,
    scene: str = "slope15",
    vx: float = 0.0,
    hold_s: float = 1.0,
    settle_s: float = 2.0,
    seconds: float = LOCAL_SECONDS,
    config: Optional[ControllerConfig] = None,
) -> dict[str, Any]:
    """Local safety (paper Sec. IV-B): a body attitude commanded away from the slope.

    On ``scene`` (default ``slope15``: spawned on a 15 deg incline facing uphill) the robot trots
    (in place for ``vx = 0``) for ``hold_s`` with the slope-aligned attitude, then is commanded a
    ``pitch`` (positive nose down) or ``roll`` offset of ``offset_deg`` from it. The local CBFs
    bound the attitude to the estimated slope +/- delta (Table I: 10 deg); the global CBF stays
    as ``config`` has it.

    Returns:
        ``max_error_deg`` / ``mean_error_deg``: max and mean of |body angle - slope angle| on
        ``axis`` (truth: body ZYX angle against the true slope at the body's heading) from
        ``hold_s + settle_s`` to the end; ``delta_deg`` (the configured tolerance), ``fell``,
        ``qp_relaxed_count`` and the run's ``walk`` dict.
    """
    if axis not in ("pitch", "roll"):
        raise ValueError(f"axis: {axis!r} (expected 'pitch' or 'roll')")
    if isinstance(offset_deg, bool) or not isinstance(offset_deg, (int, float)) or not (
        abs(offset_deg) <= 34.0
    ):
        raise ValueError(f"offset_deg: {offset_deg!r} (expected a number in [-34, 34] deg)")
    if not (hold_s >= 0 and settle_s >= 0 and seconds > hold_s + settle_s):
        raise ValueError(
            f"seconds: {seconds!r} (expected more than hold_s + settle_s = {hold_s + settle_s})"
        )
    base_cfg = config or paper_config()
    cfg = base_cfg.replace(safety=dataclasses.replace(base_cfg.safety, local_cbf=local_cbf))
    offset: dict[str, Any] = {axis: math.radians(offset_deg)}  # roll or pitch, rad
    cmd = Command(vx=vx, **offset)
    route = Route((Segment(hold_s, Command(vx=vx)), Segment(seconds - hold_s, cmd)))
    sc = load_scene(scene)
    rec = WalkRecorder(every=5)
    result = run_walk(sc, route=route, seconds=seconds, config=cfg, seed=seed, recorder=rec)
    a = rec.arrays()
    normals = np.asarray(sc.normal_at(a["base_pos"][:, 0], a["base_pos"][:, 1]), float)
    pitch_s, roll_s = slope_pitch_roll(normals, a["base_rpy"][:, 2])
    body = a["base_rpy"][:, 1] if axis == "pitch" else a["base_rpy"][:, 0]
    slope = pitch_s if axis == "pitch" else roll_s
    err = np.degrees(np.abs(body - slope))
    sel = a["t"] >= hold_s + settle_s
    delta = cfg.safety.delta_pitch if axis == "pitch" else cfg.safety.delta_roll
    return {
        "scene": sc.name,
        "axis": axis,
        "offset_deg": offset_deg,
        "local_cbf": local_cbf,
        "delta_deg": math.degrees(delta),
        "max_error_deg": float(err[sel].max()) if np.any(sel) else math.nan,
        "mean_error_deg": float(err[sel].mean()) if np.any(sel) else math.nan,
        "fell": result["fell"],
        "qp_relaxed_count": result["qp_relaxed_count"],
        "walk": result,
    }


def _check(value: Any, op: str, target: Any) -> dict[str, Any]:
    """One acceptance check in the experiments' format: ``value``, ``target``, ``op`` (the
    comparison value op target that passes) and ``passed``."""
    if op == "==":
        passed = value == target
    else:
        v = float(value)
        passed = math.isfinite(v) and {"<": v < target, "<=": v <= target, ">": v > target,
                                       ">=": v >= target}[op]
    return {"value": value, "target": target, "op": op, "passed": bool(passed)}


def cliff_acceptance(with_cbf: dict[str, Any], without_cbf: dict[str, Any]) -> dict[str, Any]:
    """The acceptance checks of a cliff pair (:func:`run_cliff` with and without CBFs).

    Without CBFs the robot falls over the front edge in the approach, its trunk nearer to the
    edge than :data:`MIN_MARGIN_M`. With CBFs it does not fall; in the approach it finds the
    hazard (:data:`MIN_HAZARD_FRACTION`), keeps the trunk :data:`MIN_MARGIN_M` and the feet on
    the plateau and stops (:data:`STOPPED_MPS`); turned left it moves again
    (:data:`MIN_LEFT_PROGRESS_M`) with the same margins and stops within
    :data:`MAX_LEFT_FINAL_MARGIN_M` of the left edge. Margins from truth, m.
    """
    off, on = without_cbf["cliff"], with_cbf["cliff"]
    a, left = on["approach"], on["left"]
    fell_in_approach = bool(without_cbf["fell"] and off["fell_phase"] == "approach")
    # A phase without samples (the run fell before it) scores NaN: failed.
    nan = math.nan
    progress = left["final_xy"][1] - left["start_xy"][1] if left.get("samples") else nan
    return {
        "without_cbf_fell_over_front_edge": _check(fell_in_approach, "==", True),
        "without_cbf_min_margin_front_m": _check(
            off["approach"].get("min_margin_front_m", nan), "<", MIN_MARGIN_M),
        "with_cbf_fell": _check(bool(with_cbf["fell"]), "==", False),
        "approach_hazard_fraction": _check(a.get("hazard_fraction", 0.0), ">",
                                           MIN_HAZARD_FRACTION),
        "approach_min_margin_m": _check(a.get("min_margin_to_edge_m", nan), ">=",
                                        MIN_MARGIN_M),
        "approach_min_foot_margin_front_m": _check(
            a.get("min_foot_margin_front_m", nan), ">=", 0.0),
        "approach_final_speed_mps": _check(a.get("final_speed_mps", nan), "<",
                                           STOPPED_MPS),
        "left_progress_m": _check(progress, ">", MIN_LEFT_PROGRESS_M),
        "left_min_margin_m": _check(left.get("min_margin_to_edge_m", nan), ">=", MIN_MARGIN_M),
        "left_min_foot_margin_m": _check(
            float(np.minimum(left.get("min_foot_margin_front_m", nan),
                             left.get("min_foot_margin_left_m", nan))), ">=", 0.0),
        "left_final_margin_left_m": _check(left.get("final_margin_left_m", nan), "<=",
                                           MAX_LEFT_FINAL_MARGIN_M),
        "left_final_speed_mps": _check(left.get("final_speed_mps", nan), "<", STOPPED_MPS),
    }


def local_acceptance(runs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The acceptance checks of :func:`run_local_safety` runs keyed ``"<axis>_with_cbf"`` and
    ``"<axis>_without_cbf"``: for each axis present, no fall in either run, the largest
    attitude error with the local CBFs within delta + :data:`LOCAL_TOLERANCE_DEG` and the mean
    error without them beyond delta + :data:`LOCAL_UNBOUNDED_EXCESS_DEG` (deg)."""
    checks: dict[str, Any] = {}
    for axis in ("pitch", "roll"):
        on, off = runs.get(f"{axis}_with_cbf"), runs.get(f"{axis}_without_cbf")
        if on is None or off is None:
            continue
        checks[f"{axis}_fell"] = _check(bool(on["fell"] or off["fell"]), "==", False)
        checks[f"{axis}_with_cbf_max_error_deg"] = _check(
            on["max_error_deg"], "<=", on["delta_deg"] + LOCAL_TOLERANCE_DEG)
        checks[f"{axis}_without_cbf_mean_error_deg"] = _check(
            off["mean_error_deg"], ">", off["delta_deg"] + LOCAL_UNBOUNDED_EXCESS_DEG)
    return checks


def run_safety_demo(
    out_dir: Union[str, Path],
    seed: int = 0,
    *,
    heading_deg: float = 0.0,
    video: bool = True,
    progress: Optional[Callable[[str], None]] = None,
) -> dict[str, Path]:
    """The cliff experiment with and without CBFs: JSON, a top-view plot and a video.

    Writes into ``out_dir``: ``safety_demo.json`` (``{"with_cbf": walk dict, "without_cbf":
    walk dict}``, each with its ``cliff`` block), ``safety_demo.png`` (top view: collection
    route, the two base paths, hazard points S and S' over time, the declared edges) and, when
    ``video`` is set, ``safety_demo.mp4`` of the run with CBFs (MUJOCO_GL=egl without a display).

    Returns:
        The written files by kind (``json``, ``png``, ``mp4``).
    """
    from ..viz.safety_plots import plot_cliff_top_view

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    say = progress or (lambda _msg: None)
    recorder = None
    if video:
        from ..viz.video import VideoRecorder

        recorder = VideoRecorder(None, out / "safety_demo.mp4")
    try:
        say("cliff run with CBFs")
        with_cbf = run_cliff(
            seed, True, heading_deg, frame_callback=recorder,
            frame_every=recorder.frame_every if recorder is not None else 17,
        )
    finally:
        if recorder is not None:
            recorder.close()
    if recorder is not None:
        files["mp4"] = recorder.path
    say("cliff run without CBFs")
    without_cbf = run_cliff(seed, False, heading_deg)
    results = {"with_cbf": with_cbf, "without_cbf": without_cbf}
    files["json"] = out / "safety_demo.json"
    # strict JSON; a metric of an empty sample is null
    write_json(files["json"], results, non_finite="null")
    files["png"] = plot_cliff_top_view(results, out / "safety_demo.png", load_scene("cliff"))
    return files


#: Distance from the spawn to the never-mapped edge of :func:`unmapped_drop_scene`, m.
UNMAPPED_EDGE_X = 1.5


def unmapped_drop_scene(height_m: float) -> Scene:
    """A plateau ``height_m`` high whose front side (x = :data:`UNMAPPED_EDGE_X`) is a sheer
    drop the robot has never seen: it spawns on the plateau at the origin facing +x; the map
    only ever knows the ground its feet touched.

    Args:
        height_m: the drop, m, in (0, 1.2].
    """
    _check_number("height_m", height_m, 0.0, 1.2, "m")
    d = {
        "name": f"unmapped_drop_{height_m:g}",
        "description": f"A plateau {height_m:g} m high, its front edge at x = "
        f"{UNMAPPED_EDGE_X:g} m never mapped; spawn on it at the origin facing +x.",
        "friction": 1.0,
        "spawn": {"x": 0.0, "y": 0.0, "yaw_deg": 0.0},
        "feature": [{
            "kind": "cliff", "name": "plateau", "center": [UNMAPPED_EDGE_X - 2.0, 0.0],
            "size": [4.0, 4.0], "height": height_m, "drop_edges": ["front"],
        }],
    }
    return scene_from_dict(d, f"unmapped drop of {height_m:g} m")


def run_unmapped_drop(
    seed: int = 0,
    height_m: float = 0.3,
    speed: float = 0.3,
    *,
    approach_s: float = 8.0,
    turn_s: float = 3.0,
    away_s: float = 4.0,
    config: Optional[ControllerConfig] = None,
) -> dict[str, Any]:
    """A drop never mapped: from the plateau of :func:`unmapped_drop_scene`, walk at ``speed``
    straight at its edge for ``approach_s``, then turn away on the spot (pi in ``turn_s``) and
    walk away for ``away_s``. The feet find the missing ground (``status.ground_misses``) and
    the global CBF must stop the body before the edge.

    Returns:
        The :func:`run_walk` dict plus ``unmapped``: ``height_m``, ``min_margin_m`` and
        ``min_foot_margin_m`` (truth, trunk origin and feet to the edge, positive on the
        plateau, during the approach), ``final_speed_mps`` (end of the approach),
        ``ground_misses``, ``footholds_off_drops``, ``drop_cells`` (most marked cells seen in
        the map, sampled at 5 Hz), ``walked_away_m`` (distance walked back from the edge after
        the turn) and ``fell_phase``.
    """
    cfg = config or ControllerConfig()
    scene = unmapped_drop_scene(height_m)
    route = Route((
        Segment(SETTLE_S, Command()),
        Segment(approach_s, Command(vx=speed)),
        Segment(turn_s, Command(yaw_rate=math.pi / turn_s)),
        Segment(away_s, Command(vx=speed)),
    ))
    t_turn = SETTLE_S + approach_s
    t_away = t_turn + turn_s
    log = CliffLog()
    last_status: dict[str, Any] = {}
    drop_cells = [0]

    def hook(sim: Go1Sim, controller: Controller) -> None:
        log(sim, controller)
        if log.tick % STATUS_EVERY == 0:
            last_status.update(controller.status().to_dict())
        if log.tick % (4 * STATUS_EVERY) == 0:
            drop_cells[0] = max(drop_cells[0],
                                int(np.count_nonzero(controller.map_arrays()["drop"])))

    result = run_walk(scene, route=route, seconds=route.duration, config=cfg, seed=seed,
                      frame_callback=hook, frame_every=1)
    edge = scene.cliff_edges[0]
    inside = (0.0, 0.0)
    t = np.asarray(log.t)
    base = np.asarray(log.base_xy)
    feet = np.asarray(log.feet_xy)
    sel = t < t_turn
    m_base = edge_margin(base[sel], edge, inside)
    m_feet = edge_margin(feet[sel], edge, inside).min(axis=1)
    tail = sel & (t >= t_turn - FINAL_SPEED_WINDOW_S)
    away = t >= t_away
    fell_at = result["fell_at_s"]
    phase = None
    if fell_at is not None:
        phase = "approach" if fell_at < t_turn else ("turn" if fell_at < t_away else "away")
    result["unmapped"] = {
        "height_m": height_m,
        "speed_mps": speed,
        "min_margin_m": float(m_base.min()),
        "min_foot_margin_m": float(m_feet.min()),
        "final_speed_mps": float(np.mean(np.asarray(log.speed)[tail])) if tail.any() else None,
        "ground_misses": int(last_status.get("ground_misses", 0)),
        "footholds_off_drops": int(last_status.get("footholds_off_drops", 0)),
        "drop_cells": drop_cells[0],
        "walked_away_m": float(base[away][-1, 0] - base[away][0, 0]) * -1.0 if away.any() else 0.0,
        "fell_phase": phase,
    }
    return result


#: Where the ledge of :func:`ledge_scene` lies: x of the plateau edge (down) or of the step's
#: face (up), m.
LEDGE_EDGE_X = {"down": 1.5, "up": 1.0}


def ledge_scene(direction: str, height_m: float) -> Scene:
    """A single ledge ``height_m`` high across the robot's path, for the step capability:
    ``"down"`` spawns it on a plateau whose front edge is at x = 1.5 m; ``"up"`` spawns it on
    the ground before a step up whose face is at x = 1.0 m (both 4 m wide, spawn at the origin
    facing +x)."""
    if direction not in LEDGE_EDGE_X:
        raise ValueError(f"direction: {direction!r} (expected 'down' or 'up')")
    _check_number("height_m", height_m, 0.0, 1.2, "m")
    centre = -1.0 if direction == "down" else 3.5
    return scene_from_dict({
        "name": f"ledge_{direction}_{height_m:g}", "friction": 1.0,
        "spawn": {"x": 0.0, "y": 0.0, "yaw_deg": 0.0},
        "feature": [{"kind": "box", "name": "ledge", "center": [centre, 0.0],
                     "size": [5.0, 4.0], "height": height_m}],
    }, f"ledge {direction} {height_m:g} m")


def run_ledge(
    direction: str, height_m: float, speed: float, seed: int = 0,
    *, config: Optional[ControllerConfig] = None, cbf: bool = False,
) -> dict[str, Any]:
    """One step-capability trial: trot at ``speed`` for 2.5 m across the ledge of
    :func:`ledge_scene` (never mapped), from estimates. ``cbf=False`` (the default) turns both
    CBFs of ``config`` off (the controller's own capability); ``cbf=True`` keeps its safety
    settings, and with them the drop detection: a foot stepping down the ledge probes for the
    ground (docs/step_capability.md, "Drops never mapped").

    Returns:
        ``direction``, ``height_m``, ``speed_mps``, ``seed``, ``cbf``, ``fell`` and ``crossed``
        (no fall, and the trunk ended beyond the ledge: on the step's top, or 0.5 m past the
        edge), ``final_position`` (truth, m), and the status counters ``ground_probes``,
        ``ground_misses`` and ``steps_down_found`` at the end.
    """
    _check_number("speed", speed, 0.0, 1.5, "m/s")
    base = config or ControllerConfig()
    cfg = base if cbf else base.replace(
        safety=dataclasses.replace(base.safety, global_cbf=False, local_cbf=False))
    route = Route((Segment(SETTLE_S, Command()), Segment(2.5 / speed, Command(vx=speed)),
                   Segment(SETTLE_S, Command())))
    counters: dict[str, int] = {}

    def hook(_sim: Go1Sim, controller: Controller) -> None:
        st = controller.status()
        counters.update(ground_probes=st.ground_probes, ground_misses=st.ground_misses,
                        steps_down_found=st.steps_down_found)

    r = run_walk(ledge_scene(direction, height_m), route=route, seconds=route.duration,
                 config=cfg, seed=seed, frame_callback=hook, frame_every=STATUS_EVERY)
    x, _, z = r["final_position"]
    beyond = z > height_m + 0.2 if direction == "up" else x > LEDGE_EDGE_X["down"] + 0.5
    return {"direction": direction, "height_m": height_m, "speed_mps": speed, "seed": seed,
            "cbf": cbf, "fell": r["fell"], "crossed": bool(beyond and not r["fell"]),
            "final_position": r["final_position"], **counters}
