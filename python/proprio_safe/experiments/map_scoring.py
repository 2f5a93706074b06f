"""Scoring estimated terrain against a scene: map cells along the path, the band between the foot
tracks, and the terrain segments (slopes, platform) the trunk walks over.

The map lives in the estimator's frame: a cell at (x, y) was written from estimated foot
positions. Two scores are given for every map quantity:

- ``world``: the cell against the true terrain at the same (x, y) (what a user of the map gets,
  localisation drift included);
- ``aligned``: the cell moved back by the estimator's base error at the tick when the trunk
  was nearest to it, ``p_true = p_cell - e(t*)`` with ``e = p_est - p_true`` (the terrain's
  shape as mapped, without the drift of the base estimate). Only the truth is used for this.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np
from scipy.spatial import cKDTree

from ..sim.scene import Scene
from .metrics import PATH_BAND_M, MapArchive

#: Half-width of the band between the left and right foot tracks (the "trench"), m; at a coarse
#: resolution the band is widened to half a cell so that it holds the cell rows nearest the path.
TRENCH_HALF_WIDTH_M = 0.05
#: Path points closer than this are merged before the nearest-point searches, m.
PATH_STEP_M = 0.005
#: A surface with a tilt below this is flat, rad.
FLAT_TILT_RAD = math.radians(0.05)


@dataclass(frozen=True)
class TerrainSegment:
    """A stretch of the walk over one uniform piece of terrain.

    Attributes:
        kind: ``"slope"`` or ``"flat"``.
        start, stop: tick range ``[start, stop)``.
        normal: the true unit normal there.
        height: the true height at the trunk's xy, mean over the stretch, m.
    """

    kind: str
    start: int
    stop: int
    normal: tuple[float, float, float]
    height: float


def yaw_of(quat: np.ndarray) -> np.ndarray:
    """Yaw (rad) of quaternions (w, x, y, z), shape (T, 4)."""
    w, x, y, z = quat[:, 0], quat[:, 1], quat[:, 2], quat[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def terrain_segments(
    scene: Scene, base_xy: np.ndarray, yaw: np.ndarray, margin: float
) -> list[TerrainSegment]:
    """Splits a walk into stretches where the terrain under the trunk and ``margin`` (m) ahead of
    and behind it (along the heading) is one plane; ticks near an edge belong to none.

    Args:
        scene: the scene.
        base_xy: true trunk xy per tick, m, (T, 2).
        yaw: true heading per tick, rad, (T,).
        margin: distance kept from every terrain edge, m.
    """
    heading = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    probes = [base_xy + s * margin * heading for s in (-1.0, 0.0, 1.0)]
    normals = [np.asarray(scene.normal_at(p[:, 0], p[:, 1])).reshape(-1, 3) for p in probes]
    heights = [np.asarray(scene.height_at(p[:, 0], p[:, 1]), dtype=float) for p in probes]
    same_normal = (np.abs(normals[0] - normals[1]).max(axis=1) < 1e-9) & (
        np.abs(normals[2] - normals[1]).max(axis=1) < 1e-9
    )
    tilt = np.arccos(np.clip(normals[1][:, 2], -1.0, 1.0))
    flat = tilt < FLAT_TILT_RAD
    level = (np.abs(heights[0] - heights[1]) < 1e-6) & (np.abs(heights[2] - heights[1]) < 1e-6)
    slope = same_normal & ~flat
    flat_ok = same_normal & flat & level
    # Label each tick; equal consecutive labels form a segment.
    labels: list[Optional[tuple]] = []
    for k in range(base_xy.shape[0]):
        if slope[k]:
            labels.append(("slope", *np.round(normals[1][k], 6)))
        elif flat_ok[k]:
            labels.append(("flat", round(float(heights[1][k]), 4)))
        else:
            labels.append(None)
    segments: list[TerrainSegment] = []
    k = 0
    while k < len(labels):
        label = labels[k]
        if label is None:
            k += 1
            continue
        j = k
        while j < len(labels) and labels[j] == label:
            j += 1
        n = normals[1][k]
        segments.append(TerrainSegment(
            kind=str(label[0]), start=k, stop=j,
            normal=(float(n[0]), float(n[1]), float(n[2])),
            height=float(np.mean(heights[1][k:j])),
        ))
        k = j
    return segments


def angle_between_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between rows of ``a`` and ``b`` (T, 3), deg."""
    na = a / np.linalg.norm(a, axis=1, keepdims=True)
    nb = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(na * nb, axis=1), -1.0, 1.0)))


def archive_cells(archive: MapArchive) -> tuple[np.ndarray, np.ndarray, float]:
    """Centres (N, 2) m and heights (N,) m of every archived cell, and the resolution (m)."""
    if archive.resolution is None or not archive.cells:
        return np.zeros((0, 2)), np.zeros(0), math.nan
    res = float(archive.resolution)
    idx = np.array(list(archive.cells.keys()), dtype=float)
    h = np.array(list(archive.cells.values()), dtype=float)
    return (idx + 0.5) * res, h, res


class PathIndex:
    """Nearest-point search on a walk's estimated path, with the base error of each point.

    Args:
        est_pos: estimated trunk positions per tick, m, (T, 3).
        true_pos: true trunk positions per tick, m, (T, 3).
    """

    def __init__(self, est_pos: np.ndarray, true_pos: np.ndarray) -> None:
        keep = [0]
        for k in range(1, est_pos.shape[0]):
            if np.hypot(*(est_pos[k, :2] - est_pos[keep[-1], :2])) >= PATH_STEP_M:
                keep.append(k)
        self.ticks = np.asarray(keep)
        self.xy = est_pos[self.ticks, :2]
        self.error = est_pos[self.ticks] - true_pos[self.ticks]
        self._tree = cKDTree(self.xy)

    def nearest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance (m) to the path and the recorded tick of the nearest path point."""
        dist, i = self._tree.query(points)
        return np.asarray(dist), self.ticks[np.asarray(i)]

    def error_at(self, points: np.ndarray) -> np.ndarray:
        """Base error ``p_est - p_true`` (m, (N, 3)) at the path point nearest to each point."""
        _, i = self._tree.query(points)
        return self.error[np.asarray(i)]

    def band_cells(self, resolution: float, half_width: float) -> np.ndarray:
        """Centres (N, 2) of every grid cell whose centre is within ``half_width`` of the path."""
        lo = self.xy.min(axis=0) - half_width - resolution
        hi = self.xy.max(axis=0) + half_width + resolution
        ix = np.arange(math.floor(lo[0] / resolution), math.ceil(hi[0] / resolution))
        iy = np.arange(math.floor(lo[1] / resolution), math.ceil(hi[1] / resolution))
        gx, gy = np.meshgrid((ix + 0.5) * resolution, (iy + 0.5) * resolution)
        centres = np.stack([gx.ravel(), gy.ravel()], axis=1)
        dist, _ = self._tree.query(centres)
        return centres[dist <= half_width + 1e-9]


def _errors(
    scene: Scene, path: PathIndex, centres: np.ndarray, heights: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World and aligned height errors (m) of map cells (centres (N, 2), heights (N,))."""
    world = heights - np.asarray(scene.height_at(centres[:, 0], centres[:, 1]), dtype=float)
    e = path.error_at(centres)
    moved = centres - e[:, :2]
    truth = np.asarray(scene.height_at(moved[:, 0], moved[:, 1]), dtype=float)
    aligned = (heights - e[:, 2]) - truth
    return world, aligned


def _rmse(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(np.sqrt(np.mean(e**2))) if e.size else math.nan


def _mae(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(np.mean(np.abs(e))) if e.size else math.nan


def _mean(e: np.ndarray) -> float:
    e = e[np.isfinite(e)]
    return float(np.mean(e)) if e.size else math.nan


def score_band(
    archive: MapArchive, scene: Scene, path: PathIndex, half_width: float
) -> dict[str, Any]:
    """Map errors over the grid cells within ``half_width`` (m) of the estimated path.

    Returns ``cells`` (cells in the band), ``known_fraction``, and over the known ones
    ``rmse_m``/``mae_m``/``mean_m`` (world) and the same with ``_aligned``.
    """
    centres, heights, res = archive_cells(archive)
    if not centres.size:
        return {"cells": 0, "known_fraction": 0.0, "rmse_m": math.nan, "mae_m": math.nan,
                "mean_m": math.nan, "rmse_m_aligned": math.nan, "mae_m_aligned": math.nan,
                "mean_m_aligned": math.nan}
    band = path.band_cells(res, half_width)
    index = {(int(math.floor(c[0] / res)), int(math.floor(c[1] / res))): i
             for i, c in enumerate(centres)}
    hits = [index.get((int(math.floor(c[0] / res)), int(math.floor(c[1] / res))))
            for c in band]
    known = np.array([i for i in hits if i is not None], dtype=int)
    if not known.size:
        return {"cells": int(band.shape[0]), "known_fraction": 0.0, "rmse_m": math.nan,
                "mae_m": math.nan, "mean_m": math.nan, "rmse_m_aligned": math.nan,
                "mae_m_aligned": math.nan, "mean_m_aligned": math.nan}
    world, aligned = _errors(scene, path, centres[known], heights[known])
    return {
        "cells": int(band.shape[0]),
        "known_fraction": known.size / band.shape[0] if band.shape[0] else 0.0,
        "rmse_m": _rmse(world),
        "mae_m": _mae(world),
        "mean_m": _mean(world),
        "rmse_m_aligned": _rmse(aligned),
        "mae_m_aligned": _mae(aligned),
        "mean_m_aligned": _mean(aligned),
    }


def score_map(archive: MapArchive, scene: Scene, path: PathIndex) -> dict[str, Any]:
    """The map along the path (cells within ``PATH_BAND_M`` of it) and between the foot tracks
    (within ``max(TRENCH_HALF_WIDTH_M, resolution / 2)``)."""
    res = archive.resolution if archive.resolution is not None else 0.0
    return {
        "path": score_band(archive, scene, path, PATH_BAND_M),
        "between_tracks": score_band(
            archive, scene, path, max(TRENCH_HALF_WIDTH_M, 0.5 * float(res))
        ),
        "path_band_m": PATH_BAND_M,
        "between_tracks_band_m": max(TRENCH_HALF_WIDTH_M, 0.5 * float(res)),
    }


def map_segment_error(
    archive: MapArchive, scene: Scene, path: PathIndex, segment: TerrainSegment,
    half_width: float = PATH_BAND_M,
) -> dict[str, float]:
    """Mean signed height error (m) of the map cells near the path whose nearest path point lies
    in ``segment`` (world and aligned)."""
    centres, heights, _ = archive_cells(archive)
    if not centres.size:
        return {"mean_m": math.nan, "mean_m_aligned": math.nan, "cells": 0}
    dist, tick = path.nearest(centres)
    sel = (dist <= half_width) & (tick >= segment.start) & (tick < segment.stop)
    if not sel.any():
        return {"mean_m": math.nan, "mean_m_aligned": math.nan, "cells": 0}
    world, aligned = _errors(scene, path, centres[sel], heights[sel])
    return {"mean_m": _mean(world), "mean_m_aligned": _mean(aligned), "cells": int(sel.sum())}
