"""Piecewise-planar strips: ``profile`` (a list of slope segments) and ``ramp``.

Both are a strip of constant width along a heading whose height is a continuous piecewise-linear
function of the distance u along the heading. Flat segments become boxes, sloped ones convex
prisms (meshes), so MuJoCo's surface is exactly the planar pieces. Renders colour sloped
pieces as ramps and flat ones as platforms.
"""

from __future__ import annotations

import bisect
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
from .geoms import add_box, add_prism

_MAX_ANGLE = 90.0


class ProfileFeature(Feature):
    """Strip starting at the line through ``start`` perpendicular to the heading.

    Keys (kind ``profile``): ``start = [x, y]`` (m, centre of the start line), ``heading_deg``,
    ``width`` (m), ``start_height`` (m, default 0) and ``segments = [[length, angle_deg], ...]``:
    horizontal length (m, > 0) and slope angle (deg, in (-90, 90), positive rises along the
    heading) of each piece in order.
    """

    kind = "profile"

    def __init__(
        self,
        common: Common,
        frame: PlanarFrame,
        width: float,
        start_height: float,
        segments: list[tuple[float, float]],
    ) -> None:
        super().__init__(common, frame)
        self.half_width = 0.5 * width
        lengths = np.array([s[0] for s in segments], dtype=float)
        self.slopes = np.tan(np.deg2rad([s[1] for s in segments]))
        self.knots_u = np.concatenate([[0.0], np.cumsum(lengths)])
        self.knots_h = start_height + np.concatenate([[0.0], np.cumsum(lengths * self.slopes)])
        self.base = min(float(self.knots_h.min()), 0.0) - SOLID_DEPTH
        # float lists for surface_local_point (scalar arithmetic, same operations as numpy's)
        self._ku: list[float] = self.knots_u.tolist()
        self._kh: list[float] = self.knots_h.tolist()
        self._slopes: list[float] = self.slopes.tolist()

    @classmethod
    def parse(cls, fields: Fields, common: Common) -> ProfileFeature:
        """Build from a validated ``[[feature]]`` table."""
        frame = read_frame(fields, "start")
        width = fields.number("width", lo=0.0, lo_open=True)
        start_height = fields.number("start_height", 0.0)
        raw = fields.raw("segments")
        expected = (
            "a non-empty list of [length, angle_deg] pairs with length > 0 (m) and "
            "-90 < angle_deg < 90"
        )
        if not isinstance(raw, list) or not raw:
            raise fields.error("segments", expected, raw)
        segments = []
        for k, seg in enumerate(raw):
            ok = (
                isinstance(seg, list)
                and len(seg) == 2
                and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in seg)
                and all(math.isfinite(x) for x in seg)
            )
            if not ok or seg[0] <= 0 or abs(seg[1]) >= _MAX_ANGLE:
                raise fields.error(f"segments[{k}]", expected, seg)
            segments.append((float(seg[0]), float(seg[1])))
        fields.values["segments"] = [list(s) for s in segments]
        return cls(common, frame, width, start_height, segments)

    @property
    def length(self) -> float:
        """Total horizontal length along the heading (m)."""
        return float(self.knots_u[-1])

    def surface_local(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        inside = inside_rectangle(u, v, 0.0, self.length, self.half_width)
        h = np.where(inside, np.interp(u, self.knots_u, self.knots_h), -np.inf)
        seg = np.clip(np.searchsorted(self.knots_u, u, side="right") - 1, 0, len(self.slopes) - 1)
        gu = np.where(inside, self.slopes[seg], 0.0)
        return h, gu, np.zeros_like(h)

    def surface_local_point(self, u: float, v: float) -> tuple[float, float, float]:
        ku, kh = self._ku, self._kh
        if not inside_rectangle_point(u, v, 0.0, ku[-1], self.half_width):
            return -math.inf, 0.0, 0.0
        j = bisect.bisect_right(ku, u) - 1  # ku[j] <= u < ku[j + 1], or u == ku[-1]
        if j == len(ku) - 1 or ku[j] == u:
            h = kh[j]  # np.interp returns the knot value exactly at a knot
        else:
            h = (kh[j + 1] - kh[j]) / (ku[j + 1] - ku[j]) * (u - ku[j]) + kh[j]
        return h, self._slopes[min(max(j, 0), len(self._slopes) - 1)], 0.0

    def footprint_local(self) -> list[tuple[float, float]]:
        return rectangle_uv(0.0, self.length, self.half_width)

    def add_geoms(self, spec: Any) -> None:
        for k, slope in enumerate(self.slopes):
            name = f"{self.common.name}_seg{k}"
            u0, u1 = float(self.knots_u[k]), float(self.knots_u[k + 1])
            h0, h1 = float(self.knots_h[k]), float(self.knots_h[k + 1])
            if slope == 0.0:
                add_box(
                    spec,
                    name,
                    self.common,
                    material_name("box"),
                    self.frame,
                    (u0, u1),
                    self.half_width,
                    (self.base, h0),
                )
            else:
                profile = [(u0, self.base), (u1, self.base), (u1, h1), (u0, h0)]
                add_prism(
                    spec,
                    name,
                    self.common,
                    material_name("ramp"),
                    self.frame,
                    profile,
                    self.half_width,
                )


class RampFeature(ProfileFeature):
    """A ramp rising (or falling) from its start line, with an optional flat plateau after it.

    Keys (kind ``ramp``): ``start``, ``heading_deg``, ``width``, ``start_height`` as for
    ``profile``; ``angle_deg`` (deg, -90 < angle < 90, != 0; negative descends); exactly one of
    ``length`` (horizontal run, m) or ``rise`` (height change magnitude, m); ``plateau``
    (length of the flat top after the ramp, m, default 0).
    """

    kind = "ramp"

    @classmethod
    def parse(cls, fields: Fields, common: Common) -> RampFeature:
        """Build from a validated ``[[feature]]`` table."""
        frame = read_frame(fields, "start")
        width = fields.number("width", lo=0.0, lo_open=True)
        start_height = fields.number("start_height", 0.0)
        angle = fields.number(
            "angle_deg", lo=-_MAX_ANGLE, hi=_MAX_ANGLE, lo_open=True, hi_open=True
        )
        if angle == 0.0:
            raise fields.error("angle_deg", "a non-zero angle (use a box for flat ground)", angle)
        fields.declare("length", "rise")
        if fields.has("length") == fields.has("rise"):
            raise fields.error("length", "exactly one of 'length' or 'rise'")
        if fields.has("length"):
            length = fields.number("length", lo=0.0, lo_open=True)
        else:
            rise = fields.number("rise", lo=0.0, lo_open=True)
            length = rise / math.tan(math.radians(abs(angle)))
        plateau = fields.number("plateau", 0.0, lo=0.0)
        segments = [(length, angle)] + ([(plateau, 0.0)] if plateau > 0.0 else [])
        return cls(common, frame, width, start_height, segments)
