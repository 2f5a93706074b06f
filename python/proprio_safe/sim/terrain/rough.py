"""Unstructured terrain: a seeded heightfield of smooth random depressions and local slopes.

The relief is a sum of Gaussian depressions and of localised slopes (a smooth step between a
hollow and a hump), added to a raised ``level`` and tapered to zero at the border so the field
meets the floor without a step. Features are at least ~0.2 m across, so a 0.02 m foot sees a
smooth surface.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .appearance import material_name
from .feature import SOLID_DEPTH, Common, Feature, read_frame, rectangle_uv
from .fields import Fields
from .frame import PlanarFrame
from .geoms import add_hfield
from .hfield import HeightGrid


def _smoothstep(t: np.ndarray) -> np.ndarray:
    t = np.clip(t, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


class RoughFeature(Feature):
    """Seeded random heightfield centred at ``center`` (see docs/scenes.md for the keys)."""

    kind = "rough"

    def __init__(self, common: Common, frame: PlanarFrame, grid: HeightGrid) -> None:
        super().__init__(common, frame)
        # Quantise exactly as MuJoCo stores it: float32 data normalised to [0, 1].
        z_min, z_max = float(grid.heights.min()), float(grid.heights.max())
        self.z_min, self.z_range = z_min, z_max - z_min
        self.normalized = ((grid.heights - z_min) / self.z_range).astype(np.float32)
        stored = z_min + self.z_range * self.normalized.astype(np.float64)
        self.grid = HeightGrid(stored, grid.half_u, grid.half_v)

    @classmethod
    def parse(cls, fields: Fields, common: Common) -> RoughFeature:
        """Build from a validated ``[[feature]]`` table (generates the relief)."""
        frame = read_frame(fields, "center")
        size_u, size_v = fields.vec("size", 2, lo=0.0, lo_open=True, what="[length, width] in m")
        seed = fields.integer("seed", lo=0, hi=2**63 - 1)
        cell = fields.number("cell", 0.05, lo=0.005, hi=0.5)
        level = fields.number("level", 0.06)
        border = fields.number("border", 0.8, lo=0.0)
        if 2.0 * border >= min(size_u, size_v):
            raise fields.error(
                "border", f"less than half the smaller size ({min(size_u, size_v) / 2:g} m)", border
            )
        n_dep = fields.integer("depressions", 10, lo=0, hi=10000)
        dep_depth = fields.interval("depression_depth", [0.02, 0.06], lo=0.0)
        dep_radius = fields.interval("depression_radius", [0.25, 0.7], lo=0.0, lo_open=True)
        n_slope = fields.integer("slopes", 8, lo=0, hi=10000)
        slope_rise = fields.interval("slope_rise", [0.02, 0.06], lo=0.0)
        slope_length = fields.interval("slope_length", [0.4, 1.0], lo=0.0, lo_open=True)
        slope_width = fields.interval("slope_width", [0.6, 1.6], lo=0.0, lo_open=True)
        max_slope_deg = fields.number(
            "max_slope_deg", 20.0, lo=0.0, hi=90.0, lo_open=True, hi_open=True
        )

        ncol = max(2, round(size_u / cell) + 1)
        nrow = max(2, round(size_v / cell) + 1)
        hu, hv = 0.5 * size_u, 0.5 * size_v
        u = np.linspace(-hu, hu, ncol)[None, :]
        v = np.linspace(-hv, hv, nrow)[:, None]
        rng = np.random.default_rng(seed)
        relief = np.zeros((nrow, ncol))

        def centres(n: int) -> tuple[np.ndarray, np.ndarray]:
            return rng.uniform(-hu + border, hu - border, n), rng.uniform(
                -hv + border, hv - border, n
            )

        cu, cv = centres(n_dep)
        depth = rng.uniform(*dep_depth, n_dep)
        sigma = 0.5 * rng.uniform(*dep_radius, n_dep)
        for k in range(n_dep):
            r2 = (u - cu[k]) ** 2 + (v - cv[k]) ** 2
            relief -= depth[k] * np.exp(-0.5 * r2 / sigma[k] ** 2)

        su, sv = centres(n_slope)
        theta = rng.uniform(-math.pi, math.pi, n_slope)
        rise = rng.uniform(*slope_rise, n_slope) * rng.choice([-1.0, 1.0], n_slope)
        length = rng.uniform(*slope_length, n_slope)
        width = rng.uniform(*slope_width, n_slope)
        for k in range(n_slope):
            c, s = math.cos(theta[k]), math.sin(theta[k])
            along = c * (u - su[k]) + s * (v - sv[k])
            across = -s * (u - su[k]) + c * (v - sv[k])
            step = rise[k] * (_smoothstep(along / length[k] + 0.5) - 0.5)
            envelope = np.exp(-((along / length[k]) ** 2) - (across / (0.5 * width[k])) ** 2)
            relief += step * envelope

        if border > 0.0:
            taper = _smoothstep((hu - np.abs(u)) / border) * _smoothstep((hv - np.abs(v)) / border)
        else:
            taper = np.ones_like(relief)
        heights = taper * (level + relief)
        if float(heights.max() - heights.min()) < 1e-4:
            raise fields.error(
                "level", "some relief (non-zero level, depressions or slopes)", level
            )
        grid = HeightGrid(heights, hu, hv)
        steepest = math.degrees(grid.max_slope())
        if steepest > max_slope_deg:
            raise fields.error(
                "max_slope_deg",
                f"a bound the generated relief satisfies (its steepest triangle is "
                f"{steepest:.1f} deg); lower the amplitudes or raise the bound",
                max_slope_deg,
            )
        return cls(common, frame, grid)

    def surface_local(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        h, gu, gv, inside = self.grid.sample(u, v)
        return np.where(inside, h, -np.inf), np.where(inside, gu, 0.0), np.where(inside, gv, 0.0)

    def surface_local_point(self, u: float, v: float) -> tuple[float, float, float]:
        if not (abs(u) <= self.grid.half_u and abs(v) <= self.grid.half_v):
            return -math.inf, 0.0, 0.0  # outside the grid (HeightGrid's inside mask)
        return super().surface_local_point(u, v)

    def footprint_local(self) -> list[tuple[float, float]]:
        return rectangle_uv(-self.grid.half_u, self.grid.half_u, self.grid.half_v)

    def add_geoms(self, spec: Any) -> None:
        bottom = min(self.z_min, 0.0) - SOLID_DEPTH
        add_hfield(
            spec,
            self.common.name,
            self.common,
            material_name(self.kind),
            self.frame,
            self.normalized,
            (self.grid.half_u, self.grid.half_v),
            self.z_min,
            self.z_range,
            self.z_min - bottom,
        )
