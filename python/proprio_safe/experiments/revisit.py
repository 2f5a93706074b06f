"""Long walks that revisit mapped ground (issue 11): does the map stay consistent with itself?

The Go1 trots a figure of eight on the ``unstructured`` heightfield (two circles of radius
:data:`RADIUS_M` through the start point, left then right, at :data:`SPEED_MPS`) for minutes.
The MPC reference integrates the command in the estimator's frame, so every lap goes over the
same map cells: each cell under the eight is mapped on the first lap and walked over again every
:func:`eight_period_s` seconds. The scene has no drop and no step taller than a few cm, so every
hazard the controller finds there is a false one.

Scores (truth is used only here):

- ``fell``; false hazards: ticks with a hazard, solves with the CBF active, map cells marked as
  drops (the scene has none);
- map self-consistency (:mod:`~proprio_safe.experiments.map_revisits`): RMSE between a cell's
  height at its first confident write and after each later walk over it, per gap;
- map error against the true terrain along the path
  (:func:`~proprio_safe.experiments.map_scoring.score_map`, world and drift-aligned);
- estimator drift: trunk position error at the end and its largest value, the height error's
  change from the first to the last minute, the horizontal error in % of the distance walked;
- memory: the process's resident set size and the map's sizes (window cells, known cells, cells
  archived for scoring) sampled every :data:`MEMORY_EVERY_S`; growth after the first minute.

The walk keeps only fixed-size arrays sized from its length up front, so the resident set it
adds itself does not grow while it runs.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from ..config import ControllerConfig
from ..controller import Command, Controller
from ..route import Route, Segment
from ..sim import Go1Sim, SensorConfig
from ..sim.scene import Scene, load_scene
from .counters import status_counters
from .map_revisits import MIN_GAP_S, RevisitTracker
from .map_scoring import PathIndex, score_map
from .metrics import MapArchive

SCENE = "unstructured"
#: Trot speed and circle radius of the figure of eight (yaw rate = speed / radius).
SPEED_MPS = 0.4
RADIUS_M = 1.0
#: Trot in place before the first circle, s.
SETTLE_S = 2.0
SECONDS = 600.0
#: Ticks between two map snapshots (0.5 s) and two truth/status samples (0.1 s).
SNAPSHOT_EVERY = 250
SAMPLE_EVERY = 50
#: Time between two memory samples, s; memory growth is measured after FIRST_MINUTE_S.
MEMORY_EVERY_S = 5.0
FIRST_MINUTE_S = 60.0
#: Acceptance (issue 11): self-consistency RMSE and resident-set growth after the first minute.
TARGET_SELF_CONSISTENCY_M = 0.02
TARGET_RSS_GROWTH_MB = 5.0
#: Cells within this distance of the tracked area's edge (the scene's bounds) are tracked, m.
TRACK_MARGIN_M = 1.0


def eight_period_s(speed: float = SPEED_MPS, radius: float = RADIUS_M) -> float:
    """Duration of one figure of eight (two full circles), s."""
    return 2.0 * (2.0 * math.pi * radius / speed)


def figure_eight_route(seconds: float, *, speed: float = SPEED_MPS,
                       radius: float = RADIUS_M) -> Route:
    """Trot in place for :data:`SETTLE_S`, then alternate a left and a right full circle of
    ``radius`` (m) at ``speed`` (m/s) until ``seconds`` (s): a figure of eight through the start
    point, repeated."""
    if not (speed > 0 and radius > 0 and seconds > 0):
        raise ValueError(f"figure_eight_route: seconds {seconds!r}, speed {speed!r}, radius "
                         f"{radius!r} (expected all > 0)")
    circle = 2.0 * math.pi * radius / speed
    segments = [Segment(SETTLE_S, Command())]
    t, left = SETTLE_S, True
    while t < seconds:
        wz = speed / radius if left else -speed / radius
        segments.append(Segment(circle, Command(vx=speed, yaw_rate=wz)))
        t += circle
        left = not left
    return Route(tuple(segments))


def rss_mb() -> Optional[float]:
    """Resident set size of this process, MB (Linux ``/proc``; None elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):
        return None
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


@dataclass
class RevisitWalk:
    """One recorded revisit walk, ready to be scored several ways.

    Attributes:
        scene: the scene.
        fell, fell_at_s: whether and when (s) the walk ended with a fall.
        seconds: simulated time walked, s.
        t, true_pos, est_pos: samples every :data:`SAMPLE_EVERY` ticks: time s (T,), true and
            estimated trunk positions m (T, 3).
        hazard_ticks: samples with a hazard in the status; ``hazard_solves``, ``mpc_solves``:
            the status counters at the end; ``max_drop_cells``: most drop cells in a snapshot.
        tracker: the map's first mappings and revisits.
        archive: every cell's last height (for the error against the truth).
        memory: per memory sample: ``t`` s, ``rss_mb``, ``window_cells``, ``known_cells``,
            ``archive_cells``.
        counters: the status counters at the end (:func:`~.counters.status_counters`).
        realtime_factor: simulated over wall time.
    """

    scene: Scene
    fell: bool
    fell_at_s: Optional[float]
    seconds: float
    t: np.ndarray
    true_pos: np.ndarray
    est_pos: np.ndarray
    hazard_ticks: int
    hazard_solves: int
    mpc_solves: int
    max_drop_cells: int
    tracker: RevisitTracker
    archive: MapArchive
    memory: dict[str, np.ndarray]
    counters: dict[str, int]
    realtime_factor: float


def walk_revisits(
    seconds: float = SECONDS,
    *,
    seed: int = 0,
    config: Optional[ControllerConfig] = None,
    sensors: Optional[SensorConfig] = None,
    model_path: Optional[str] = None,
    scene: str | Scene = SCENE,
    progress: Optional[Callable[[float], None]] = None,
) -> RevisitWalk:
    """Walks the figure of eight for ``seconds`` (s) and records what the scores need.

    Args:
        seconds: simulated time, s.
        seed: seed of the sensor noise and faults.
        config: controller configuration (default :class:`ControllerConfig`).
        sensors: the simulated sensors (default ideal: :class:`SensorConfig`).
        model_path: another Go1 MJCF with the standard names.
        scene: the ground (default ``unstructured``).
        progress: called with the fraction done about 100 times.
    """
    import time

    scene_obj = scene if isinstance(scene, Scene) else load_scene(scene)
    cfg = (config or ControllerConfig()).validate()
    route = figure_eight_route(seconds)
    sim = Go1Sim(scene_obj, model_path=model_path, seed=seed, sensors=sensors)
    state = sim.reset()
    controller = Controller(cfg)
    controller.reset(state, position=sim.truth().base_pos)
    n_ticks = int(round(seconds / sim.control_dt))
    xmin, xmax, ymin, ymax = scene_obj.bounds()
    m = TRACK_MARGIN_M
    tracker = RevisitTracker((xmin - m, xmax + m, ymin - m, ymax + m),
                             float(controller.map_arrays()["resolution"]))
    archive = MapArchive()
    n_samples = n_ticks // SAMPLE_EVERY + 1
    t_s = np.full(n_samples, np.nan)
    true_pos = np.full((n_samples, 3), np.nan)
    est_pos = np.full((n_samples, 3), np.nan)
    mem_every = max(1, int(round(MEMORY_EVERY_S / sim.control_dt)))
    n_mem = n_ticks // mem_every + 1
    memory = {k: np.full(n_mem, np.nan) for k in
              ("t", "rss_mb", "window_cells", "known_cells", "archive_cells")}
    hazard_ticks = max_drop = samples = mem_samples = 0
    fell, fell_at = False, None
    report_every = max(1, n_ticks // 100)
    wall0 = time.perf_counter()
    for tick in range(n_ticks):
        t = tick * sim.control_dt
        state = sim.step(controller.step(state, route.command_at(t)))
        if tick % SAMPLE_EVERY == 0 or tick % SNAPSHOT_EVERY == SNAPSHOT_EVERY - 1:
            pos = sim.base_truth()[0]
            status = controller.status()
            est = np.asarray(status.estimate_position, dtype=float)
            if tick % SAMPLE_EVERY == 0:
                t_s[samples], true_pos[samples], est_pos[samples] = t, pos, est
                samples += 1
                hazard_ticks += status.hazard is not None
            if tick % SNAPSHOT_EVERY == SNAPSHOT_EVERY - 1:
                arrays = controller.map_arrays()
                tracker.add(arrays, t, float(est[2] - pos[2]))
                archive.add(arrays)
                max_drop = max(max_drop, int(np.count_nonzero(arrays["drop"])))
        if tick % mem_every == 0:
            arrays = controller.map_arrays()
            row = {"t": t, "rss_mb": rss_mb(), "window_cells": arrays["heights"].size,
                   "known_cells": int(np.count_nonzero(arrays["known"])),
                   "archive_cells": len(archive.cells)}
            for k, v in row.items():
                memory[k][mem_samples] = math.nan if v is None else v
            mem_samples += 1
        if progress is not None and tick % report_every == 0:
            progress(tick / n_ticks)
        if tick % 5 == 0 and sim.fell():
            fell, fell_at = True, t
            break
    wall = time.perf_counter() - wall0
    status = controller.status()
    return RevisitWalk(
        scene=scene_obj, fell=fell, fell_at_s=fell_at, seconds=float(sim.time),
        t=t_s[:samples], true_pos=true_pos[:samples], est_pos=est_pos[:samples],
        hazard_ticks=int(hazard_ticks), hazard_solves=int(status.hazard_solves),
        mpc_solves=int(status.mpc_solves), max_drop_cells=max_drop, tracker=tracker,
        archive=archive, memory={k: v[:mem_samples] for k, v in memory.items()},
        counters=status_counters(status),
        realtime_factor=float(sim.time / wall) if wall > 0 else math.nan,
    )


def _growth(t: np.ndarray, v: np.ndarray, after_s: float) -> dict[str, float]:
    """Growth of a sampled size after ``after_s``: last - first sample after it, and the
    largest rise above that first sample."""
    sel = (t >= after_s) & np.isfinite(v)
    if np.count_nonzero(sel) < 2:
        return {"growth": math.nan, "max_rise": math.nan}
    x = v[sel]
    return {"growth": float(x[-1] - x[0]), "max_rise": float(np.max(x) - x[0])}


def score_drift(walk: RevisitWalk) -> dict[str, Any]:
    """Estimator drift: final and largest horizontal error (m), horizontal error at the end in %
    of the distance walked, the height error's mean over the first and the last minute, its
    change, and its mean in each minute (m)."""
    e = walk.est_pos - walk.true_pos
    horiz = np.hypot(e[:, 0], e[:, 1])
    steps = np.diff(walk.true_pos[:, :2], axis=0)
    distance = float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))
    first = walk.t <= walk.t[0] + FIRST_MINUTE_S
    last = walk.t >= walk.t[-1] - FIRST_MINUTE_S
    z_first = float(np.mean(e[first, 2]))
    z_last = float(np.mean(e[last, 2]))
    return {
        "distance_m": distance,
        "final_error_m": [float(v) for v in e[-1]],
        "horizontal_error_final_m": float(horiz[-1]),
        "horizontal_error_max_m": float(np.max(horiz)),
        "horizontal_error_pct_of_distance": 100.0 * float(horiz[-1]) / distance
        if distance > 0 else math.nan,
        "height_error_mean_first_minute_m": z_first,
        "height_error_mean_last_minute_m": z_last,
        "height_drift_m": z_last - z_first,
        "height_error_mae_m": float(np.mean(np.abs(e[:, 2]))),
        "height_error_per_minute_m": [
            float(np.mean(e[(walk.t >= t0) & (walk.t < t0 + 60.0), 2]))
            for t0 in np.arange(0.0, float(walk.t[-1]) + 1e-9, 60.0)
            if np.any((walk.t >= t0) & (walk.t < t0 + 60.0))
        ],
    }


def score_memory(walk: RevisitWalk, after_s: float = FIRST_MINUTE_S) -> dict[str, Any]:
    """Growth after ``after_s`` (s) of the resident set (MB) and of the map's sizes (cells); the
    tracker's fixed size (MB)."""
    mem = walk.memory
    out: dict[str, Any] = {"after_s": after_s, "samples": int(mem["t"].size),
                           "tracker_mb": walk.tracker.nbytes() / 1e6}
    for key in ("rss_mb", "window_cells", "known_cells", "archive_cells"):
        g = _growth(mem["t"], mem[key], after_s)
        finite = mem[key][np.isfinite(mem[key])]
        out[key] = {"first": float(finite[0]) if finite.size else math.nan,
                    "last": float(finite[-1]) if finite.size else math.nan, **g}
    return out


def score_revisit_walk(walk: RevisitWalk, *, min_gap_s: float = MIN_GAP_S) -> dict[str, Any]:
    """The experiment's results for one walk (see the module docs), self-consistency over the
    revisits at least ``min_gap_s`` (s) after the first mapping."""
    consistency = walk.tracker.score(min_gap_s)
    path = PathIndex(walk.est_pos, walk.true_pos)
    memory = score_memory(walk)
    solves = max(1, walk.mpc_solves)
    results: dict[str, Any] = {
        "experiment": "revisit",
        "scene": walk.scene.name,
        "route": {"kind": "figure_eight", "speed_mps": SPEED_MPS, "radius_m": RADIUS_M,
                  "eight_period_s": eight_period_s()},
        "seconds": walk.seconds,
        "fell": walk.fell,
        "fell_at_s": walk.fell_at_s,
        "false_hazards": {
            "hazard_samples": walk.hazard_ticks,
            "cbf_active_solves": walk.hazard_solves,
            "cbf_active_fraction": walk.hazard_solves / solves,
            "max_drop_cells": walk.max_drop_cells,
            "scene_has_hazards": bool(walk.scene.cliff_edges),
        },
        "self_consistency": consistency,
        "self_consistency_by_gap": walk.tracker.by_gap(),
        "map": score_map(walk.archive, walk.scene, path),
        "drift": score_drift(walk),
        "memory": memory,
        "counters": walk.counters,
        "realtime_factor": walk.realtime_factor,
    }
    fh = results["false_hazards"]
    no_false = (fh["hazard_samples"] == 0 and fh["cbf_active_solves"] == 0
                and fh["max_drop_cells"] == 0)
    rss = memory["rss_mb"]["max_rise"]
    sizes_flat = all(memory[k]["max_rise"] <= 0 for k in ("window_cells",))
    results["acceptance"] = {
        "no_fall": {"value": walk.fell, "target": False, "op": "==", "passed": not walk.fell},
        "no_false_hazard": {"value": fh["hazard_samples"] + fh["cbf_active_solves"]
                            + fh["max_drop_cells"], "target": 0, "op": "==",
                            "passed": bool(no_false)},
        "self_consistency_rmse_m": {
            "value": consistency["rmse_m"], "target": TARGET_SELF_CONSISTENCY_M, "op": "<=",
            "passed": bool(consistency["rmse_m"] <= TARGET_SELF_CONSISTENCY_M)},
        "rss_growth_mb": {"value": rss, "target": TARGET_RSS_GROWTH_MB, "op": "<=",
                          "passed": bool(rss <= TARGET_RSS_GROWTH_MB and sizes_flat)},
    }
    return results


def run_revisit_experiment(
    seconds: float = SECONDS,
    *,
    seed: int = 0,
    sensors: Optional[SensorConfig] = None,
    config: Optional[ControllerConfig] = None,
    model_path: Optional[str] = None,
    progress: Optional[Callable[[float], None]] = None,
) -> dict[str, Any]:
    """:func:`walk_revisits` then :func:`score_revisit_walk` (arguments as there)."""
    walk = walk_revisits(seconds, seed=seed, config=config, sensors=sensors,
                         model_path=model_path, progress=progress)
    return score_revisit_walk(walk)


def _cm(v: float) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{100 * v:.2f}"


def format_table(results: dict[str, Any]) -> str:
    """A text table of the revisit experiment."""
    c, d, m = results["self_consistency"], results["drift"], results["memory"]
    fh, mp = results["false_hazards"], results["map"]["path"]
    lines = [
        f"revisit: figure of eight (r {results['route']['radius_m']} m, "
        f"{results['route']['speed_mps']} m/s, {results['route']['eight_period_s']:.1f} s a "
        f"lap) on {results['scene']}, {results['seconds']:.0f} s, fell {results['fell']}",
        f"false hazards: {fh['hazard_samples']} hazard samples, {fh['cbf_active_solves']} "
        f"CBF-active solves, {fh['max_drop_cells']} drop cells",
        f"self-consistency (revisits >= {c['min_gap_s']:.0f} s after first mapping): RMSE "
        f"{_cm(c['rmse_m'])} cm (drift-aligned {_cm(c['rmse_m_aligned'])} cm), mean "
        f"{_cm(c['mean_m'])} cm, max {_cm(c['max_abs_m'])} cm over {c['revisits']} revisits; "
        f"{c['cells_revisited']}/{c['cells_mapped']} mapped cells revisited "
        f"({100 * c['revisited_fraction']:.0f} %)",
        f"{'gap s':>12s} {'revisits':>9s} {'RMSE cm':>8s} {'aligned':>8s} {'mean cm':>8s}",
    ]
    for row in results["self_consistency_by_gap"]:
        lo, hi = row["gap_s"]
        label = f"{lo:.0f}-{hi:.0f}" if hi is not None else f">= {lo:.0f}"
        lines.append(f"{label:>12s} {row['revisits']:9d} {_cm(row['rmse_m']):>8s} "
                     f"{_cm(row['rmse_m_aligned']):>8s} {_cm(row['mean_m']):>8s}")
    lines += [
        f"map vs truth along the path: RMSE {_cm(mp['rmse_m'])} cm (aligned "
        f"{_cm(mp['rmse_m_aligned'])} cm), known {100 * mp['known_fraction']:.0f} %",
        f"drift over {d['distance_m']:.1f} m: horizontal {_cm(d['horizontal_error_final_m'])} cm "
        f"at the end ({d['horizontal_error_pct_of_distance']:.2f} % of the distance, max "
        f"{_cm(d['horizontal_error_max_m'])} cm); height error first minute "
        f"{_cm(d['height_error_mean_first_minute_m'])} cm, last minute "
        f"{_cm(d['height_error_mean_last_minute_m'])} cm",
        "height error per minute, cm: "
        + " ".join(_cm(v) for v in d["height_error_per_minute_m"]),
        f"memory after {m['after_s']:.0f} s: RSS {m['rss_mb']['first']:.1f} -> "
        f"{m['rss_mb']['last']:.1f} MB (max rise {m['rss_mb']['max_rise']:.2f} MB); window "
        f"{m['window_cells']['last']:.0f} cells (growth {m['window_cells']['growth']:.0f}), "
        f"known {m['known_cells']['last']:.0f} (growth {m['known_cells']['growth']:.0f}), "
        f"archive {m['archive_cells']['last']:.0f} (growth {m['archive_cells']['growth']:.0f})",
        f"counters: {', '.join(f'{k} {v}' for k, v in results['counters'].items())}; "
        f"real-time factor {results['realtime_factor']:.2f}",
    ]
    for key, a in results["acceptance"].items():
        lines.append(f"  {key:26s} {a['value']!s:>10.10s} {a['op']} {a['target']!s:<6s} "
                     f"{'PASS' if a['passed'] else 'FAIL'}")
    return "\n".join(lines)
