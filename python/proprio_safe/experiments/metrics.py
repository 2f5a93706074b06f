"""Scoring a walk against the simulator's ground truth: estimation and safety metrics.

The controller never sees these numbers; they only grade what it estimated and did.
"""

from __future__ import annotations

import math
from typing import Any, Optional

import numpy as np

from ..sim.scene import Scene

#: Lateral half-width of the band around the true path whose map cells are scored, m.
PATH_BAND_M = 0.15


def _body_z(q: np.ndarray) -> np.ndarray:
    """Body z axis in the world of a unit quaternion (w, x, y, z), body to world: the third
    column of its rotation matrix."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def _clip_unit(c: float) -> float:
    """``float(np.clip(c, -1, 1))`` for a float (NaN stays NaN)."""
    return min(max(c, -1.0), 1.0)


class MapArchive:
    """Keeps the last known height of every map cell seen in periodic snapshots of the scrolling
    map window, so that a long walk can be scored over its whole path."""

    def __init__(self) -> None:
        self.resolution: Optional[float] = None
        self.cells: dict[tuple[int, int], float] = {}

    def add(self, arrays: dict[str, Any]) -> None:
        """Adds one ``map_arrays()`` snapshot (heights (ny, nx) with NaN unknown, x0, y0, res)."""
        res = float(arrays["resolution"])
        self.resolution = res
        heights = np.asarray(arrays["heights"])
        known = np.asarray(arrays["known"], dtype=bool)
        ix0 = int(round(float(arrays["x0"]) / res))
        iy0 = int(round(float(arrays["y0"]) / res))
        rows, cols = np.nonzero(known)
        keys = zip((ix0 + cols).tolist(), (iy0 + rows).tolist())
        self.cells.update(zip(keys, heights[rows, cols].astype(float).tolist()))

    def score(self, scene: Scene, path_xy: np.ndarray) -> dict[str, float]:
        """RMSE against ``scene.height_at`` and coverage over cells within PATH_BAND_M of the
        path (cell centres)."""
        if self.resolution is None or len(path_xy) == 0:
            return {"map_rmse_m": math.nan, "map_coverage": 0.0, "map_cells_scored": 0}
        res = self.resolution
        # cells whose centre lies within the band of some path point, in the order point, dx, dy
        reach = int(math.ceil(PATH_BAND_M / res))
        pts = np.asarray(path_xy, dtype=float)[:: max(1, len(path_xy) // 2000)]
        offsets = np.arange(-reach, reach + 1)
        dx = np.repeat(offsets, offsets.size)[None, :]
        dy = np.tile(offsets, offsets.size)[None, :]
        kx = np.floor(pts[:, :1] / res).astype(int) + dx
        ky = np.floor(pts[:, 1:2] / res).astype(int) + dy
        near = ((kx + 0.5) * res - pts[:, :1]) ** 2 + ((ky + 0.5) * res - pts[:, 1:2]) ** 2 <= (
            PATH_BAND_M**2
        )
        band = set(zip(kx[near].tolist(), ky[near].tolist()))
        if not band:
            return {"map_rmse_m": math.nan, "map_coverage": 0.0, "map_cells_scored": 0}
        known = [(k, self.cells[k]) for k in band if k in self.cells]
        if not known:
            return {"map_rmse_m": math.nan, "map_coverage": 0.0, "map_cells_scored": 0}
        idx = np.array([k for k, _ in known], dtype=float)
        est = np.array([h for _, h in known])
        true = np.asarray(scene.height_at((idx[:, 0] + 0.5) * res, (idx[:, 1] + 0.5) * res))
        ok = np.isfinite(true)
        err = est[ok] - true[ok]
        return {
            "map_rmse_m": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
            "map_coverage": len(known) / len(band),
            "map_cells_scored": int(err.size),
        }


class WalkScorer:
    """Accumulates per-tick estimation and safety errors of one walk."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.pos_err: list[np.ndarray] = []
        self.vel_err: list[np.ndarray] = []
        self.plane_err_deg: list[float] = []
        self.contact_hits = 0
        self.contact_total = 0
        self.path: list[np.ndarray] = []
        self.margins: list[float] = []
        self.attitude_err_deg: list[float] = []
        self.hazard_ticks = 0
        self.ticks = 0
        self.maps = MapArchive()

    def update(self, truth: Any, status: Any) -> None:
        """One tick: ``truth`` from ``Go1Sim.truth()``, ``status`` from ``Controller.status()``."""
        self.ticks += 1
        p = np.asarray(truth.base_pos)
        self.path.append(p[:2].copy())
        self.pos_err.append(np.abs(np.asarray(status.estimate_position) - p))
        self.vel_err.append(
            np.abs(np.asarray(status.estimate_velocity) - np.asarray(truth.base_lin_vel_world))
        )
        n_true = np.asarray(self.scene.normal_at(float(p[0]), float(p[1])), dtype=float)
        n_est = np.asarray(status.estimate_plane_normal, dtype=float)
        cosang = _clip_unit(float(n_true @ n_est / np.linalg.norm(n_est)))
        self.plane_err_deg.append(math.degrees(math.acos(cosang)))
        est_c = np.asarray(status.contact_estimate, dtype=bool)
        self.contact_hits += int(np.sum(est_c == np.asarray(truth.foot_contact, dtype=bool)))
        self.contact_total += 4
        if status.hazard is not None:
            self.hazard_ticks += 1
        if self.scene.cliff_edges:
            margin = self._edge_margin(p[:2])
            if margin is not None:
                self.margins.append(margin)
        # Body attitude vs the true slope seen with the body's heading.
        self.attitude_err_deg.append(
            math.degrees(math.acos(_clip_unit(float(_body_z(truth.base_quat) @ n_true))))
        )

    def _edge_sides(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """Per declared edge: its end points and the sign (+1/-1) of the cross product that
        points to its high side (the plateau), from the scene's true heights."""
        sides = []
        for (x0, y0), (x1, y1) in self.scene.cliff_edges:
            a, b = np.array([x0, y0], float), np.array([x1, y1], float)
            ab = b - a
            mid = 0.5 * (a + b)
            left = mid + 0.3 * np.array([-ab[1], ab[0]]) / np.linalg.norm(ab)
            right = 2 * mid - left
            high_left = float(self.scene.height_at(*left)) > float(self.scene.height_at(*right))
            sides.append((a, b, 1.0 if high_left else -1.0))
        return sides

    def _edge_margin(self, xy: np.ndarray) -> Optional[float]:
        """Signed horizontal distance of the base to the nearest declared cliff edge: positive
        on the edge's high side, negative once past it. None until the base has stood on the
        high side of some edge (a run may start on the low ground and climb up first)."""
        if not hasattr(self, "_sides"):
            self._sides = self._edge_sides()
            self._on_top = [False] * len(self._sides)
        best: Optional[float] = None
        for k, (a, b, high) in enumerate(self._sides):
            ab = b - a
            t = float(np.clip((xy - a) @ ab / (ab @ ab), 0.0, 1.0))
            dist = float(np.linalg.norm(xy - (a + t * ab)))
            cross = ab[0] * (xy[1] - a[1]) - ab[1] * (xy[0] - a[0])
            signed = dist if np.sign(cross) == high else -dist
            if signed > 0 and 0.0 < t < 1.0:
                self._on_top[k] = True
            if self._on_top[k] and (best is None or abs(signed) < abs(best)):
                best = signed
        return best

    def estimation(self) -> dict[str, Any]:
        """The ``estimation`` block of the walk JSON."""
        pe = np.asarray(self.pos_err)
        ve = np.asarray(self.vel_err)
        out: dict[str, Any] = {
            "base_position_mae_m": pe.mean(axis=0).tolist() if pe.size else [math.nan] * 3,
            "base_velocity_mae_mps": ve.mean(axis=0).tolist() if ve.size else [math.nan] * 3,
            "plane_angle_error_deg_mean": float(np.mean(self.plane_err_deg))
            if self.plane_err_deg
            else math.nan,
            "contact_accuracy": self.contact_hits / self.contact_total
            if self.contact_total
            else math.nan,
        }
        out.update(self.maps.score(self.scene, np.asarray(self.path)))
        return out

    def safety(self, status: Any) -> dict[str, Any]:
        """The ``safety`` block of the walk JSON."""
        solves = max(1, int(status.mpc_solves))
        return {
            "hazard_detected": self.hazard_ticks > 0,
            "min_margin_to_edge_m": float(min(self.margins)) if self.margins else None,
            "cbf_active_fraction": int(status.hazard_solves) / solves,
            "max_pitch_roll_error_deg": float(max(self.attitude_err_deg))
            if self.attitude_err_deg
            else math.nan,
            "qp_relaxed_count": int(status.qp_relaxed_count),
        }
