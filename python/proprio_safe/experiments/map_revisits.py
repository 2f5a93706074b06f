"""Map self-consistency over a long walk: the height a cell got when it was first mapped against
the height it gets when the robot walks over it again minutes later.

:class:`RevisitTracker` reads periodic ``map_arrays()`` snapshots of the scrolling map window
(estimator frame) into fixed arrays over the scene's area, so its memory is set once by the area
and never grows with the walk's length. Per cell:

- **first mapping**: the first snapshot in which the cell is known with a confidence of at least
  ``min_confidence`` (the first confident write); its height, time, and the estimator's height
  error then (from the truth, kept only for the drift-aligned score);
- **revisit**: the cell changes in a snapshot after at least ``min_gap_s`` without a change (the
  fusion map writes every cell under the support triangles at every tick, so an unchanged cell
  is one the feet left); the revisit ends at the first snapshot in which the cell no longer
  changes, and its settled height is compared with the first mapping.

Each revisit adds its error ``h_revisit - h_first`` to the bin of its gap (time from the first
mapping to the revisit), in world terms and aligned (each height minus the estimator's height
error at its time: the map's own inconsistency without the drift of the trunk estimate).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

#: Confidence from which a written cell counts as mapped (sum of sample weights: about ten
#: ticks under the support triangles; the cap is 50).
MIN_CONFIDENCE = 5.0
#: A write after at least this long without one is a revisit, s.
MIN_GAP_S = 10.0
#: Lower edges of the gap bins of the revisit errors, s (the last bin is open).
GAP_BINS_S = (10.0, 30.0, 60.0, 120.0, 240.0, 480.0)


class RevisitTracker:
    """First mapping and revisits of every map cell in a fixed area (see the module docs).

    Args:
        bounds: (xmin, xmax, ymin, ymax) of the tracked area, estimator frame, m; cells outside
            are not tracked (counted in ``untracked_writes``).
        resolution: the map's cell side, m.
        min_confidence: confidence of a first mapping.
        min_gap_s: quiet time before a write counts as a revisit, s.
        gap_bins_s: lower edges of the gap bins, s, increasing, the first >= ``min_gap_s``.
    """

    def __init__(
        self,
        bounds: tuple[float, float, float, float],
        resolution: float,
        *,
        min_confidence: float = MIN_CONFIDENCE,
        min_gap_s: float = MIN_GAP_S,
        gap_bins_s: Sequence[float] = GAP_BINS_S,
    ) -> None:
        xmin, xmax, ymin, ymax = (float(b) for b in bounds)
        if not (resolution > 0 and xmax > xmin and ymax > ymin):
            raise ValueError(f"RevisitTracker: bounds {bounds!r} / resolution {resolution!r} "
                             "(expected xmin < xmax, ymin < ymax, resolution > 0)")
        edges = np.asarray(gap_bins_s, dtype=float)
        if edges.size == 0 or np.any(np.diff(edges) <= 0) or edges[0] < min_gap_s:
            raise ValueError(f"gap_bins_s: {tuple(gap_bins_s)!r} (expected increasing edges, "
                             f"the first >= min_gap_s = {min_gap_s})")
        self.resolution = float(resolution)
        self.min_confidence = float(min_confidence)
        self.min_gap_s = float(min_gap_s)
        self.gap_bins_s = edges
        self.ix0 = int(math.floor(xmin / resolution))
        self.iy0 = int(math.floor(ymin / resolution))
        self.nx = int(math.ceil(xmax / resolution)) - self.ix0
        self.ny = int(math.ceil(ymax / resolution)) - self.iy0
        shape = (self.ny, self.nx)
        nan = np.full(shape, np.nan)
        self.prev_h = nan.copy()
        self.first_h = nan.copy()
        self.first_t = nan.copy()
        self.first_ez = nan.copy()
        self.last_change_t = np.full(shape, -np.inf)
        self.revisit_start_t = nan.copy()
        self.in_revisit = np.zeros(shape, dtype=bool)
        self.revisits = np.zeros(shape, dtype=np.int32)
        self.max_gap_s = np.zeros(shape)
        nb = edges.size
        self.bin_count = np.zeros(nb, dtype=np.int64)
        self.bin_sq = np.zeros(nb)
        self.bin_sq_aligned = np.zeros(nb)
        self.bin_sum = np.zeros(nb)
        self.bin_max_abs = np.zeros(nb)
        self.snapshots = 0
        self.untracked_writes = 0

    def add(self, arrays: dict[str, Any], t: float, height_error: float) -> None:
        """One ``map_arrays()`` snapshot at time ``t`` (s), with the estimator's trunk height
        error ``z_est - z_true`` (m) at that time."""
        res = float(arrays["resolution"])
        if abs(res - self.resolution) > 1e-12:
            raise ValueError(f"arrays.resolution: {res} (the tracker was built for "
                             f"{self.resolution})")
        heights = np.asarray(arrays["heights"], dtype=float)
        conf = np.asarray(arrays["confidence"], dtype=float)
        known = np.asarray(arrays["known"], dtype=bool)
        wy, wx = heights.shape
        # window column i is global cell wx0 + i; clip the window to the tracked area
        wx0 = int(round(float(arrays["x0"]) / res)) - self.ix0
        wy0 = int(round(float(arrays["y0"]) / res)) - self.iy0
        gx0, gx1 = max(wx0, 0), min(wx0 + wx, self.nx)
        gy0, gy1 = max(wy0, 0), min(wy0 + wy, self.ny)
        self.snapshots += 1
        inside = np.zeros_like(known)
        if gx0 < gx1 and gy0 < gy1:
            inside[gy0 - wy0:gy1 - wy0, gx0 - wx0:gx1 - wx0] = True
        self.untracked_writes += int(np.count_nonzero(known & ~inside))
        if gx0 >= gx1 or gy0 >= gy1:
            return
        g = (slice(gy0, gy1), slice(gx0, gx1))
        w = (slice(gy0 - wy0, gy1 - wy0), slice(gx0 - wx0, gx1 - wx0))
        h, c, k = heights[w], conf[w], known[w]
        prev = self.prev_h[g]
        changed = k & ~(h == prev)  # NaN (unknown before) compares unequal
        first = self.first_h[g]
        new_first = k & (c >= self.min_confidence) & np.isnan(first)
        if new_first.any():
            first[new_first] = h[new_first]
            self.first_t[g][new_first] = t
            self.first_ez[g][new_first] = height_error
        mapped = ~np.isnan(first) & ~new_first
        in_rev = self.in_revisit[g]
        start = changed & mapped & ~in_rev & (t - self.last_change_t[g] >= self.min_gap_s)
        if start.any():
            self.revisit_start_t[g][start] = t
            in_rev |= start
        end = in_rev & k & ~changed
        if end.any():
            gap = self.revisit_start_t[g][end] - self.first_t[g][end]
            err = h[end] - first[end]
            aligned = (h[end] - height_error) - (first[end] - self.first_ez[g][end])
            b = np.searchsorted(self.gap_bins_s, gap, side="right") - 1
            ok = b >= 0
            np.add.at(self.bin_count, b[ok], 1)
            np.add.at(self.bin_sq, b[ok], err[ok] ** 2)
            np.add.at(self.bin_sq_aligned, b[ok], aligned[ok] ** 2)
            np.add.at(self.bin_sum, b[ok], err[ok])
            np.maximum.at(self.bin_max_abs, b[ok], np.abs(err[ok]))
            self.revisits[g][end] += 1
            mg = self.max_gap_s[g]
            mg[end] = np.maximum(mg[end], gap)
            in_rev &= ~end
        self.last_change_t[g][changed] = t
        prev[k] = h[k]

    def nbytes(self) -> int:
        """Bytes held by the tracker's arrays (fixed at construction)."""
        return sum(a.nbytes for a in vars(self).values() if isinstance(a, np.ndarray))

    def score(self, min_gap_s: float = MIN_GAP_S) -> dict[str, Any]:
        """Self-consistency over the revisits whose gap is at least ``min_gap_s`` (s; the bins
        from the one holding it on, so it is rounded down to a bin edge).

        Returns ``rmse_m`` (world), ``rmse_m_aligned`` (without the trunk's height drift),
        ``mean_m`` (signed), ``max_abs_m``, ``revisits`` (revisit events scored),
        ``cells_mapped``, ``cells_revisited`` (cells with a revisit at least that late) and
        ``revisited_fraction`` (of the mapped cells), and ``min_gap_s`` (the bin edge used).
        """
        b0 = max(0, int(np.searchsorted(self.gap_bins_s, min_gap_s, side="right")) - 1)
        sel = slice(b0, None)
        n = int(self.bin_count[sel].sum())
        edge = float(self.gap_bins_s[b0])
        mapped = int(np.count_nonzero(~np.isnan(self.first_h)))
        revisited = int(np.count_nonzero(self.max_gap_s >= edge))
        return {
            "min_gap_s": edge,
            "revisits": n,
            "rmse_m": math.sqrt(self.bin_sq[sel].sum() / n) if n else math.nan,
            "rmse_m_aligned": math.sqrt(self.bin_sq_aligned[sel].sum() / n) if n else math.nan,
            "mean_m": float(self.bin_sum[sel].sum() / n) if n else math.nan,
            "max_abs_m": float(self.bin_max_abs[sel].max()) if n else math.nan,
            "cells_mapped": mapped,
            "cells_revisited": revisited,
            "revisited_fraction": revisited / mapped if mapped else 0.0,
        }

    def by_gap(self) -> list[dict[str, Any]]:
        """One row per gap bin: ``gap_s`` [low, high) (high None for the last), ``revisits``,
        ``rmse_m``, ``rmse_m_aligned``, ``mean_m`` (NaN for an empty bin)."""
        rows = []
        for i, lo in enumerate(self.gap_bins_s):
            n = int(self.bin_count[i])
            hi = float(self.gap_bins_s[i + 1]) if i + 1 < self.gap_bins_s.size else None
            rows.append({
                "gap_s": [float(lo), hi],
                "revisits": n,
                "rmse_m": math.sqrt(self.bin_sq[i] / n) if n else math.nan,
                "rmse_m_aligned": math.sqrt(self.bin_sq_aligned[i] / n) if n else math.nan,
                "mean_m": float(self.bin_sum[i] / n) if n else math.nan,
            })
        return rows
