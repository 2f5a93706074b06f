"""Box / platform feature: a rectangular solid with a flat top."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .appearance import material_name
from .feature import (
    SOLID_DEPTH,
    Common,
    Feature,
    inside_rectangle,
    inside_rectangle_point,
    read_frame,
    rectangle_uv,
)
from .fields import Fields
from .frame import PlanarFrame
from .geoms import add_box


class BoxFeature(Feature):
    """Flat-topped box centred at ``center``, ``size = [length, width]`` along/across heading.

    Keys: ``center = [x, y]`` (m), ``size = [length, width]`` (m, > 0), ``height`` (top z, m),
    ``heading_deg`` (deg), ``base`` (bottom z, m; default 5 cm below min(height, 0)).
    """

    kind = "box"

    def __init__(
        self,
        common: Common,
        frame: PlanarFrame,
        length: float,
        width: float,
        top: float,
        base: float,
    ) -> None:
        super().__init__(common, frame)
        self.half_length = 0.5 * length
        self.half_width = 0.5 * width
        self.top = top
        self.base = base

    @classmethod
    def read_geometry(cls, fields: Fields) -> tuple[PlanarFrame, float, float, float, float]:
        """Frame, length, width, top and base of a box-like table."""
        frame = read_frame(fields, "center")
        length, width = fields.vec("size", 2, lo=0.0, lo_open=True, what="[length, width] in m")
        top = fields.number("height")
        base = fields.number("base", min(top, 0.0) - SOLID_DEPTH)
        if base >= top:
            raise fields.error("base", f"a bottom z below height = {top:g}", base)
        return frame, length, width, top, base

    @classmethod
    def parse(cls, fields: Fields, common: Common) -> BoxFeature:
        """Build from a validated ``[[feature]]`` table."""
        return cls(common, *cls.read_geometry(fields))

    def surface_local(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inside = inside_rectangle(u, v, -self.half_length, self.half_length, self.half_width)
        h = np.where(inside, self.top, -np.inf)
        return h, np.zeros_like(h), np.zeros_like(h)

    def surface_local_point(self, u: float, v: float) -> tuple[float, float, float]:
        inside = inside_rectangle_point(u, v, -self.half_length, self.half_length, self.half_width)
        return (self.top if inside else -math.inf), 0.0, 0.0

    def footprint_local(self) -> list[tuple[float, float]]:
        return rectangle_uv(-self.half_length, self.half_length, self.half_width)

    def add_geoms(self, spec: Any) -> None:
        add_box(
            spec,
            self.common.name,
            self.common,
            material_name(self.kind),
            self.frame,
            (-self.half_length, self.half_length),
            self.half_width,
            (self.base, self.top),
        )
