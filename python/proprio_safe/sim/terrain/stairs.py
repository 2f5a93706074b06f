"""Straight staircase: ``steps`` boxes of equal rise and run, the last one extended by a landing."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .appearance import material_name
from .feature import (
    SOLID_DEPTH,
    Common,
    Feature,
    Segment,
    inside_rectangle,
    inside_rectangle_point,
    read_frame,
    rectangle_uv,
)
from .fields import Fields
from .frame import PlanarFrame
from .geoms import add_box


class StairsFeature(Feature):
    """Stairs going up along the heading from the first step's nose line through ``start``.

    Keys: ``start = [x, y]`` (m), ``heading_deg``, ``steps`` (count >= 1), ``rise`` (m, > 0),
    ``run`` (tread depth, m, > 0), ``width`` (m, > 0), ``start_height`` (m, default 0: the level
    below the first step), ``landing`` (extra flat length after the top step, m, default 0).
    Step i (0-based) has its top at ``start_height + (i + 1) * rise``.
    """

    kind = "stairs"

    def __init__(
        self,
        common: Common,
        frame: PlanarFrame,
        steps: int,
        rise: float,
        run: float,
        width: float,
        start_height: float,
        landing: float,
    ) -> None:
        super().__init__(common, frame)
        self.steps, self.rise, self.run = steps, rise, run
        self.half_width = 0.5 * width
        self.start_height = start_height
        self.landing = landing
        self.base = min(start_height, 0.0) - SOLID_DEPTH

    @classmethod
    def parse(cls, fields: Fields, common: Common) -> StairsFeature:
        """Build from a validated ``[[feature]]`` table."""
        frame = read_frame(fields, "start")
        steps = fields.integer("steps", lo=1, hi=1000)
        rise = fields.number("rise", lo=0.0, lo_open=True)
        run = fields.number("run", lo=0.0, lo_open=True)
        width = fields.number("width", lo=0.0, lo_open=True)
        start_height = fields.number("start_height", 0.0)
        landing = fields.number("landing", 0.0, lo=0.0)
        return cls(common, frame, steps, rise, run, width, start_height, landing)

    @property
    def length(self) -> float:
        """Horizontal length from the first nose to the end of the landing (m)."""
        return self.steps * self.run + self.landing

    def surface_local(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inside = inside_rectangle(u, v, 0.0, self.length, self.half_width)
        step = np.clip(np.floor(u / self.run), 0, self.steps - 1)
        h = np.where(inside, self.start_height + (step + 1.0) * self.rise, -np.inf)
        return h, np.zeros_like(h), np.zeros_like(h)

    def surface_local_point(self, u: float, v: float) -> tuple[float, float, float]:
        if not inside_rectangle_point(u, v, 0.0, self.length, self.half_width):
            return -math.inf, 0.0, 0.0
        step = min(max(float(math.floor(u / self.run)), 0.0), float(self.steps - 1))
        return self.start_height + (step + 1.0) * self.rise, 0.0, 0.0

    def footprint_local(self) -> list[tuple[float, float]]:
        return rectangle_uv(0.0, self.length, self.half_width)

    def outline(self) -> list[Segment]:
        noses = [
            (
                self.frame.to_world(i * self.run, -self.half_width),
                self.frame.to_world(i * self.run, self.half_width),
            )
            for i in range(1, self.steps)
        ]
        return super().outline() + noses

    def add_geoms(self, spec: Any) -> None:
        for i in range(self.steps):
            u1 = (i + 1) * self.run + (self.landing if i == self.steps - 1 else 0.0)
            add_box(
                spec,
                f"{self.common.name}_step{i}",
                self.common,
                material_name(self.kind),
                self.frame,
                (i * self.run, u1),
                self.half_width,
                (self.base, self.start_height + (i + 1) * self.rise),
            )
