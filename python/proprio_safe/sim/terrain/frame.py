"""A feature's planar frame: origin in the world xy plane and heading about world z."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

#: Coordinates of one point (float) or of many (array): the frame maps both alike.
Coord = TypeVar("Coord", float, np.ndarray)


@dataclass(frozen=True)
class PlanarFrame:
    """Local frame (u along the heading, v to its left) of a terrain feature.

    Attributes:
        x, y: origin in world coordinates (m).
        heading: rotation of the local u axis from world +x, counter-clockwise (rad).
    """

    x: float
    y: float
    heading: float

    @property
    def quat(self) -> list[float]:
        """Orientation as a (w, x, y, z) quaternion about world z."""
        return [math.cos(self.heading / 2.0), 0.0, 0.0, math.sin(self.heading / 2.0)]

    def to_local(self, x: Coord, y: Coord) -> tuple[Coord, Coord]:
        """World xy (m) -> local uv (m)."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        dx, dy = x - self.x, y - self.y
        return c * dx + s * dy, -s * dx + c * dy

    def to_world(self, u: float, v: float) -> tuple[float, float]:
        """Local uv (m) -> world xy (m) of one point."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        return self.x + c * u - s * v, self.y + s * u + c * v

    def gradient_to_world(self, gu: Coord, gv: Coord) -> tuple[Coord, Coord]:
        """Height gradient (dh/du, dh/dv) -> (dh/dx, dh/dy)."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        return c * gu - s * gv, s * gu + c * gv

    def offset(self, u: float, v: float) -> PlanarFrame:
        """The same heading with the origin moved to local (u, v)."""
        x, y = self.to_world(u, v)
        return PlanarFrame(x, y, self.heading)
