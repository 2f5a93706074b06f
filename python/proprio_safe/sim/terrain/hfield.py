"""Height of a MuJoCo heightfield between its grid nodes, with MuJoCo's own triangulation.

MuJoCo splits every grid cell into two triangles along the diagonal from node (r, c) to node
(r + 1, c + 1) (row r along +v, column c along +u) and interpolates linearly in each; ray casts
(``mj_ray``) and contacts see exactly these planes. Evaluating the same triangles here keeps the
scene's ground truth within float32 rounding of MuJoCo's geometry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class HeightGrid:
    """Regular grid of node heights centred on the local origin.

    Attributes:
        heights: (nrow, ncol) node heights (m); row index along v, column index along u.
        half_u, half_v: half extents (m); nodes span [-half_u, half_u] x [-half_v, half_v].
    """

    heights: np.ndarray
    half_u: float
    half_v: float

    @property
    def spacing(self) -> tuple[float, float]:
        """Node spacing (du, dv) in m."""
        nrow, ncol = self.heights.shape
        return 2.0 * self.half_u / (ncol - 1), 2.0 * self.half_v / (nrow - 1)

    def _cells(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        nrow, ncol = self.heights.shape
        du, dv = self.spacing
        fc = (u + self.half_u) / du
        fr = (v + self.half_v) / dv
        # NaN points (outside anyway) get cell 0 instead of an invalid index
        c0 = np.clip(np.nan_to_num(np.floor(fc), nan=0.0), 0, ncol - 2).astype(np.intp)
        r0 = np.clip(np.nan_to_num(np.floor(fr), nan=0.0), 0, nrow - 2).astype(np.intp)
        inside = (np.abs(u) <= self.half_u) & (np.abs(v) <= self.half_v)
        return c0, r0, fc - c0, fr - r0, inside

    def sample(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Height (m), gradient (dh/du, dh/dv) and inside-mask at local points."""
        c0, r0, tx, ty, inside = self._cells(u, v)
        H = self.heights
        h00 = H[r0, c0]
        h01 = H[r0, c0 + 1]
        h10 = H[r0 + 1, c0]
        h11 = H[r0 + 1, c0 + 1]
        lower = tx >= ty  # triangle (00, 01, 11), else (00, 10, 11)
        dh_dtx = np.where(lower, h01 - h00, h11 - h10)
        dh_dty = np.where(lower, h11 - h01, h10 - h00)
        h = h00 + tx * dh_dtx + ty * dh_dty
        du, dv = self.spacing
        return h, dh_dtx / du, dh_dty / dv, inside

    def max_slope(self) -> float:
        """Steepest triangle of the grid (rad)."""
        H = self.heights
        du, dv = self.spacing
        g = []
        for dtx, dty in (
            (H[:-1, 1:] - H[:-1, :-1], H[1:, 1:] - H[:-1, 1:]),
            (H[1:, 1:] - H[1:, :-1], H[1:, :-1] - H[:-1, :-1]),
        ):
            g.append(np.hypot(dtx / du, dty / dv).max())
        return float(np.arctan(max(g)))
