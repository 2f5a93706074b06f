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


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (n, 3) arrays, summed left to right as ``a[i] @ b[i]`` sums a
    3-vector (so the scores are those of the per-sample formulation, bit for bit)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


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
    """Accumulates the ground truth and the estimates of one walk at its sampled ticks and
    scores them at the end.

    A sample only stores numbers (:meth:`sample`); the per-sample metrics, and the terrain
    lookups they need, are evaluated over all samples at once when a block of the result is
    asked for (:meth:`estimation`, :meth:`safety`, :meth:`settled_means`).
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.ticks = 0
        self.hazard_ticks = 0
        self.maps = MapArchive()
        self._time: list[float] = []
        self._truth: list[np.ndarray] = []  # per sample: pos (3), quat (4), v world (3), w body (3)
        self._contact: list[np.ndarray] = []
        self._est: list[tuple[Any, Any, Any]] = []  # position, velocity, plane normal
        self._est_contact: list[Any] = []
        self._scored: Optional[dict[str, Any]] = None

    def update(self, truth: Any, status: Any) -> None:
        """One sample: ``truth`` from ``Go1Sim.truth()``, ``status`` from
        ``Controller.status()``."""
        self.sample(truth.time_s, truth.base_pos, truth.base_quat, truth.base_lin_vel_world,
                    truth.base_ang_vel_body, truth.foot_contact, status)

    def sample(self, time_s: float, base_pos: np.ndarray, base_quat: np.ndarray,
               base_lin_vel_world: np.ndarray, base_ang_vel_body: np.ndarray,
               foot_contact: np.ndarray, status: Any) -> None:
        """One sample: the trunk's true state (the fields of ``Go1Sim.base_truth()``: position
        m, quaternion (w, x, y, z), world-frame velocity m/s, body-frame angular velocity
        rad/s), the feet's true contacts (4,) at ``time_s`` (s) and ``Controller.status()``."""
        self.ticks += 1
        self._time.append(time_s)
        self._truth.append(np.concatenate((base_pos, base_quat, base_lin_vel_world,
                                           base_ang_vel_body)))
        self._contact.append(foot_contact)
        self._est.append((status.estimate_position, status.estimate_velocity,
                          status.estimate_plane_normal))
        self._est_contact.append(status.contact_estimate)
        if status.hazard is not None:
            self.hazard_ticks += 1
        self._scored = None

    def _score(self) -> dict[str, Any]:
        """The per-sample errors, evaluated over all samples (cached until the next sample)."""
        if self._scored is not None:
            return self._scored
        n = len(self._truth)
        truth = np.asarray(self._truth, dtype=float).reshape(n, 13)
        pos, quat, vel, omega = truth[:, :3], truth[:, 3:7], truth[:, 7:10], truth[:, 10:]
        est = np.asarray(self._est, dtype=float).reshape(n, 3, 3)
        n_true = np.asarray(self.scene.normal_at(pos[:, 0], pos[:, 1]), dtype=float).reshape(n, 3)
        n_est = est[:, 2]
        cos_plane = _dot(n_true, n_est) / np.sqrt(_dot(n_est, n_est))
        w, x, y, z = quat.T
        body_z = np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)],
                          axis=1)
        cos_att = _dot(body_z, n_true)
        contact_true = np.asarray(self._contact, dtype=bool).reshape(n, 4)
        contact_est = np.asarray(self._est_contact, dtype=bool).reshape(n, 4)
        margins: list[float] = []
        if self.scene.cliff_edges:
            self._sides = self._edge_sides()
            self._on_top = [False] * len(self._sides)  # the walk replayed from its start
            for xy in pos[:, :2]:
                margin = self._edge_margin(xy)
                if margin is not None:
                    margins.append(margin)
        self._scored = {
            "time": np.asarray(self._time, dtype=float),
            "pos": pos, "quat": quat, "vel": vel, "omega": omega,
            "pos_err": np.abs(est[:, 0] - pos),
            "vel_err": np.abs(est[:, 1] - vel),
            "plane_err_deg": np.degrees(np.arccos(np.clip(cos_plane, -1.0, 1.0))),
            "attitude_err_deg": np.degrees(np.arccos(np.clip(cos_att, -1.0, 1.0))),
            "contact_hits": int(np.sum(contact_est == contact_true)),
            "margins": margins,
        }
        return self._scored

    def settled_means(self, settle_s: float) -> tuple[np.ndarray, float]:
        """Over the samples at or after ``settle_s`` (s): the mean body-frame (vx m/s, vy m/s,
        yaw rate rad/s) and the mean trunk height above the terrain below it (m); NaN when there
        is no such sample."""
        sc = self._score()
        keep = sc["time"] >= settle_s
        if not keep.any():
            return np.full(3, math.nan), math.nan
        pos, quat, vel = sc["pos"][keep], sc["quat"][keep], sc["vel"][keep]
        w, x, y, z = quat.T
        # columns of the body-to-world rotation: v_body[i] = column i . v_world
        col0 = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)], 1)
        col1 = np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)], 1)
        v_body = np.stack([_dot(col0, vel), _dot(col1, vel), sc["omega"][keep][:, 2]], axis=1)
        ground = np.asarray(self.scene.height_at(pos[:, 0], pos[:, 1]), dtype=float)
        return v_body.mean(axis=0), float(np.mean(pos[:, 2] - ground))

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
        if not self._truth:
            out: dict[str, Any] = {
                "base_position_mae_m": [math.nan] * 3,
                "base_velocity_mae_mps": [math.nan] * 3,
                "plane_angle_error_deg_mean": math.nan,
                "contact_accuracy": math.nan,
            }
            out.update(self.maps.score(self.scene, np.zeros((0, 2))))
            return out
        sc = self._score()
        out = {
            "base_position_mae_m": sc["pos_err"].mean(axis=0).tolist(),
            "base_velocity_mae_mps": sc["vel_err"].mean(axis=0).tolist(),
            "plane_angle_error_deg_mean": float(np.mean(sc["plane_err_deg"])),
            "contact_accuracy": sc["contact_hits"] / (4 * len(self._truth)),
        }
        out.update(self.maps.score(self.scene, sc["pos"][:, :2]))
        return out

    def safety(self, status: Any) -> dict[str, Any]:
        """The ``safety`` block of the walk JSON."""
        solves = max(1, int(status.mpc_solves))
        margins: list[float] = []
        attitude: list[float] = []
        if self._truth:
            sc = self._score()
            margins, attitude = sc["margins"], sc["attitude_err_deg"].tolist()
        return {
            "hazard_detected": self.hazard_ticks > 0,
            "min_margin_to_edge_m": float(min(margins)) if margins else None,
            "cbf_active_fraction": int(status.hazard_solves) / solves,
            "max_pitch_roll_error_deg": float(max(attitude)) if attitude else math.nan,
            "qp_relaxed_count": int(status.qp_relaxed_count),
        }
