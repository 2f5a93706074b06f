"""Terrain estimation experiment (paper Sec. V-A): maps and support planes on the slope course.

One walk over ``paper_slopes`` (flat, 10 deg up, 0.44 m platform, 15 deg down, flat) with the
controller on its own estimates is recorded once; the recorded LowState stream is then replayed
offline with each terrain method at each map resolution, so every variant sees the same data:

- map: the paper's triangle fusion (Algorithm 1) vs the point-updating baseline, at 0.2, 0.1 and
  0.05 m cells (the paper's comparison figure);
- support plane: the PCA plane of each map vs the local slope approximation.

Scores (truth used only here): the plane's angle to the true slope normal on each slope (trunk
more than ``EDGE_MARGIN_M`` from the slope's edges), the plane and map height on the platform,
the map along the path, and the band between the left and right foot tracks (the "trench" the
point-updating method leaves at high resolution). Map scores are given in the world frame and
drift-aligned (see :mod:`proprio_safe.experiments.map_scoring`).
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from ..config import ControllerConfig, EstimatorConfig
from ..controller import Command
from .map_scoring import (
    PathIndex,
    TerrainSegment,
    angle_between_deg,
    map_segment_error,
    score_map,
    terrain_segments,
    yaw_of,
)
from .recording import Recording, Replay, record_walk, replay_recording

SCENE = "paper_slopes"
#: Trot at 0.4 m/s for 25 s: about 10 m, across both slopes and the platform.
COMMAND = Command(vx=0.4)
SECONDS = 25.0
#: Distance kept from every slope/platform edge when scoring the plane, m.
EDGE_MARGIN_M = 0.3
MAP_METHODS = ("fusion", "point")
PLANE_BASELINE = "local-slope"
#: The resolution the acceptance targets refer to (the controller's default), m.
ACCEPTANCE_RESOLUTION = 0.05

#: Acceptance targets: (key, target, description).
TARGETS = {
    "plane_error_slope1_deg": 0.5,
    "plane_error_slope2_deg": 0.5,
    "platform_height_error_cm": 1.0,
    "between_tracks_mae_cm": 1.0,
    "map_rmse_m": 0.02,
}


def _segments_of_interest(segments: list[TerrainSegment]) -> dict[str, Optional[TerrainSegment]]:
    """The first two slopes and the highest flat stretch between them (the platform)."""
    slopes = [s for s in segments if s.kind == "slope"]
    s1 = slopes[0] if slopes else None
    s2 = slopes[1] if len(slopes) > 1 else None
    platform = None
    if s1 is not None and s2 is not None:
        between = [s for s in segments
                   if s.kind == "flat" and s.start >= s1.stop and s.stop <= s2.start]
        if between:
            platform = max(between, key=lambda s: s.height)
    return {"slope1": s1, "platform": platform, "slope2": s2}


def _segment_json(rec: Recording, s: Optional[TerrainSegment]) -> Optional[dict[str, Any]]:
    if s is None:
        return None
    n = np.asarray(s.normal)
    return {
        "kind": s.kind,
        "ticks": [s.start, s.stop],
        "t_s": [float(rec.t[s.start]), float(rec.t[s.stop - 1])],
        "x_m": [float(rec.base_pos[s.start, 0]), float(rec.base_pos[s.stop - 1, 0])],
        "slope_deg": float(math.degrees(math.acos(min(1.0, float(n[2]))))),
        "height_m": s.height,
    }


def score_replay(
    rec: Recording, rep: Replay, parts: dict[str, Optional[TerrainSegment]], with_map: bool
) -> dict[str, Any]:
    """The plane, platform and map scores of one replayed variant."""
    true_n = np.asarray(rec.scene.normal_at(rec.base_pos[:, 0], rec.base_pos[:, 1]))
    angle = angle_between_deg(rep.plane_normal, true_n.reshape(-1, 3))
    err = rep.position - rec.base_pos
    out: dict[str, Any] = {"plane_error_deg": {}, "plane_error_deg_max": {}}
    for name in ("slope1", "slope2", "platform"):
        s = parts[name]
        sl = slice(s.start, s.stop) if s is not None else slice(0, 0)
        out["plane_error_deg"][name] = float(np.mean(angle[sl])) if s is not None else math.nan
        out["plane_error_deg_max"][name] = float(np.max(angle[sl])) if s is not None else math.nan
    p = parts["platform"]
    path = PathIndex(rep.position, rec.base_pos)
    if p is not None:
        sl = slice(p.start, p.stop)
        h_plane = rep.plane_height_at(sl, rep.position[sl, :2])
        out["platform"] = {
            "true_height_m": p.height,
            "plane_height_error_cm": 100.0 * float(np.mean(h_plane - p.height)),
            "plane_height_error_cm_aligned": 100.0 * float(
                np.mean(h_plane - err[sl, 2] - p.height)),
        }
        if with_map:
            m = map_segment_error(rep.maps, rec.scene, path, p)
            out["platform"]["map_height_error_cm"] = 100.0 * m["mean_m"]
            out["platform"]["map_height_error_cm_aligned"] = 100.0 * m["mean_m_aligned"]
            out["platform"]["map_cells"] = m["cells"]
    else:
        out["platform"] = None
    if with_map:
        out["map"] = score_map(rep.maps, rec.scene, path)
    out["base_error"] = {
        "z_mae_m": float(np.mean(np.abs(err[:, 2]))),
        "final_m": [float(v) for v in err[-1]],
    }
    return out


def _estimator_config(method: str, resolution: float) -> ControllerConfig:
    return ControllerConfig(
        estimator=dataclasses.replace(EstimatorConfig(), map_method=method, resolution=resolution)
    )


def acceptance(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The acceptance checks of the experiment: measured value, target and pass/fail.

    All refer to the fusion method at ``ACCEPTANCE_RESOLUTION`` (world frame): mean plane angle
    error on each slope <= 0.5 deg; |platform plane height error| <= 1 cm; mean absolute error
    of the between-track cells <= 1 cm; map RMSE along the path <= 0.02 m.
    """
    v = results["methods"]["fusion"][f"{ACCEPTANCE_RESOLUTION:g}"]
    measured = {
        "plane_error_slope1_deg": v["plane_error_deg"]["slope1"],
        "plane_error_slope2_deg": v["plane_error_deg"]["slope2"],
        "platform_height_error_cm": abs(v["platform"]["plane_height_error_cm"])
        if v["platform"] else math.nan,
        "between_tracks_mae_cm": 100.0 * v["map"]["between_tracks"]["mae_m"],
        "map_rmse_m": v["map"]["path"]["rmse_m"],
    }
    return {k: {"value": measured[k], "target": TARGETS[k], "op": "<=",
                "passed": bool(math.isfinite(measured[k]) and measured[k] <= TARGETS[k])}
            for k in TARGETS}


def run_terrain_experiment(
    seed: int = 0,
    resolutions: Sequence[float] = (0.2, 0.1, 0.05),
    out_dir: Optional[str | os.PathLike[str]] = None,
    *,
    seconds: float = SECONDS,
) -> dict[str, Any]:
    """Runs the terrain estimation experiment (see the module docs).

    Args:
        seed: seed of the sensor noise of the recorded walk.
        resolutions: map cell sizes to compare, m.
        out_dir: when given, the figures ``terrain_maps.png`` and ``terrain_planes.png`` are
            written there.
        seconds: duration of the recorded walk, s.

    Returns:
        ``segments`` (the slope/platform stretches scored), ``methods[method][resolution]``
        (``plane_error_deg`` per stretch, ``platform`` height errors in cm, ``map`` scores:
        ``path`` and ``between_tracks`` with ``rmse_m``, ``mae_m``, ``known_fraction``, world
        and ``_aligned``), ``plane_baseline`` (local slope), ``acceptance`` and ``figures``.
    """
    for r in resolutions:
        if not (isinstance(r, (int, float)) and 0.01 <= r <= 0.5):
            raise ValueError(f"resolutions: {r!r} (expected cell sizes in [0.01, 0.5] m)")
    rec = record_walk(SCENE, COMMAND, seconds, seed=seed)
    yaw = yaw_of(rec.base_quat)
    segments = terrain_segments(rec.scene, rec.base_pos[:, :2], yaw, EDGE_MARGIN_M)
    parts = _segments_of_interest(segments)
    results: dict[str, Any] = {
        "experiment": "terrain",
        "scene": rec.scene.name,
        "seed": seed,
        "seconds": float(rec.t[-1] + rec.dt),
        "command_vx": COMMAND.vx,
        "fell": rec.fell,
        "distance_m": float(rec.base_pos[-1, 0] - rec.base_pos[0, 0]),
        "edge_margin_m": EDGE_MARGIN_M,
        "segments": {k: _segment_json(rec, s) for k, s in parts.items()},
        "methods": {m: {} for m in MAP_METHODS},
    }
    replays: dict[tuple[str, float], Replay] = {}
    for method in MAP_METHODS:
        for res in resolutions:
            rep = replay_recording(rec, _estimator_config(method, float(res)))
            replays[(method, float(res))] = rep
            results["methods"][method][f"{res:g}"] = score_replay(rec, rep, parts, True)
    base = replay_recording(rec, _estimator_config(PLANE_BASELINE, ACCEPTANCE_RESOLUTION))
    results["plane_baseline"] = {PLANE_BASELINE: score_replay(rec, base, parts, False)}
    if f"{ACCEPTANCE_RESOLUTION:g}" in results["methods"]["fusion"]:
        results["acceptance"] = acceptance(results)
    if out_dir is not None:
        from ..viz.estimation_plots import plot_terrain_maps, plot_terrain_planes

        out = Path(out_dir)
        results["figures"] = [
            str(plot_terrain_maps(rec.scene, rec.base_pos, replays, out / "terrain_maps.png")),
            str(plot_terrain_planes(rec, replays, base, parts, out / "terrain_planes.png")),
        ]
    return results


def format_table(results: dict[str, Any]) -> str:
    """A text table of the terrain experiment."""
    lines = [
        f"terrain estimation on {results['scene']} (seed {results['seed']}, "
        f"{results['seconds']:.1f} s, {results['distance_m']:.2f} m, fell {results['fell']})",
        f"{'method':12s} {'res':>5s} {'slope1':>7s} {'slope2':>7s} {'platf':>7s} "
        f"{'plat_h':>7s} {'plat_h*':>7s} {'rmse':>6s} {'rmse*':>6s} {'cover':>6s} "
        f"{'trMAE':>6s} {'trMAE*':>6s} {'trKnown':>7s}",
        f"{'':12s} {'m':>5s} {'deg':>7s} {'deg':>7s} {'deg':>7s} {'cm':>7s} {'cm':>7s} "
        f"{'cm':>6s} {'cm':>6s} {'':>6s} {'cm':>6s} {'cm':>6s} {'':>7s}",
    ]

    def row(name: str, res: str, v: dict[str, Any]) -> str:
        pe = v["plane_error_deg"]
        pl = v["platform"] or {}
        m = v.get("map")
        text = (f"{name:12s} {res:>5s} {pe['slope1']:7.3f} {pe['slope2']:7.3f} "
                f"{pe['platform']:7.3f} {pl.get('plane_height_error_cm', math.nan):7.2f} "
                f"{pl.get('plane_height_error_cm_aligned', math.nan):7.2f}")
        if m is not None:
            p, b = m["path"], m["between_tracks"]
            text += (f" {100 * p['rmse_m']:6.2f} {100 * p['rmse_m_aligned']:6.2f} "
                     f"{p['known_fraction']:6.2f} {100 * b['mae_m']:6.2f} "
                     f"{100 * b['mae_m_aligned']:6.2f} {b['known_fraction']:7.2f}")
        return text

    for method, by_res in results["methods"].items():
        for res, v in by_res.items():
            lines.append(row(method, res, v))
    for name, v in results["plane_baseline"].items():
        lines.append(row(name, f"{ACCEPTANCE_RESOLUTION:g}", v))
    lines.append("(* drift-aligned: map/plane moved back by the base estimate's error; "
                 "platf = plane error on the platform; tr = between the foot tracks)")
    for key, a in results.get("acceptance", {}).items():
        lines.append(f"  {key:26s} {a['value']:8.3f} <= {a['target']:<6g} "
                     f"{'PASS' if a['passed'] else 'FAIL'}")
    return "\n".join(lines)

