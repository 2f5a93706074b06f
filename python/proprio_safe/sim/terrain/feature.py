"""Base class of terrain features and the options every feature shares."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, Optional

import numpy as np

from .fields import Fields
from .frame import PlanarFrame

Segment = tuple[tuple[float, float], tuple[float, float]]

# Every terrain solid extends this far (m) below the lowest of its top surface and z = 0, so it
# reads as solid ground and a foot never sees its underside.
SOLID_DEPTH = 0.05

# MuJoCo's default torsional and rolling friction, kept when a scene gives only sliding friction.
_TORSIONAL, _ROLLING = 0.005, 0.0001


@dataclass(frozen=True)
class Surface:
    """Top surface of one feature sampled at points.

    Attributes:
        height: surface height (m); -inf where the feature does not cover the point.
        grad_x, grad_y: height gradient dh/dx, dh/dy (world frame, dimensionless).
    """

    height: np.ndarray
    grad_x: np.ndarray
    grad_y: np.ndarray


@dataclass(frozen=True)
class Common:
    """Options shared by all features.

    Attributes:
        index: position in the scene's ``[[feature]]`` array (0-based).
        name: geom name prefix (``terrain_<index>_<kind>`` unless the scene names it).
        friction: MuJoCo (sliding, torsional, rolling) friction of the feature's geoms.
        rgba: colour override, or None for the kind's default material.
    """

    index: int
    name: str
    friction: tuple[float, float, float]
    rgba: Optional[tuple[float, float, float, float]]


def read_friction(fields: Fields, key: str, default: Any) -> tuple[float, float, float]:
    """Friction as a sliding coefficient or a [sliding, torsional, rolling] list."""
    fields.declare(key)
    if fields.has(key) and isinstance(fields.raw(key), list):
        mu = fields.vec(key, 3, lo=0.0, what="[sliding, torsional, rolling]")
        if mu[0] <= 0.0:
            raise fields.error(key, "a sliding friction > 0", list(mu))
        return mu  # type: ignore[return-value]
    if isinstance(default, (tuple, list)):
        if not fields.has(key):
            fields.values[key] = list(default)
            return tuple(default)  # type: ignore[return-value]
        default = default[0]
    mu0 = fields.number(key, default, lo=0.0, lo_open=True)
    return (mu0, _TORSIONAL, _ROLLING)


def read_common(
    fields: Fields, index: int, kind: str, default_friction: tuple[float, float, float]
) -> Common:
    """Read ``name``, ``friction`` and ``rgba`` of a feature table."""
    name = fields.string("name", f"terrain_{index}_{kind}")
    if not name.startswith("terrain_"):
        name = "terrain_" + name
    friction = read_friction(fields, "friction", default_friction)
    rgba = None
    fields.declare("rgba")
    if fields.has("rgba"):
        rgba = fields.vec("rgba", 4, lo=0.0, hi=1.0, what="[r, g, b, a]")
    return Common(index=index, name=name, friction=friction, rgba=rgba)  # type: ignore[arg-type]


def read_frame(fields: Fields, origin_key: str) -> PlanarFrame:
    """The feature's origin ``[x, y]`` (m) and ``heading_deg`` (deg, default 0)."""
    x, y = fields.vec(origin_key, 2, what="[x, y] in m")
    heading = fields.number("heading_deg", 0.0, lo=-360.0, hi=360.0)
    return PlanarFrame(x, y, float(np.deg2rad(heading)))


class Feature(ABC):
    """One terrain element: its true top surface and the MuJoCo geoms that realise it."""

    kind: ClassVar[str]

    def __init__(self, common: Common, frame: PlanarFrame) -> None:
        self.common = common
        self.frame = frame

    @abstractmethod
    def surface_local(
        self, u: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Height (m, -inf where uncovered) and gradient (dh/du, dh/dv) in the local frame."""

    @abstractmethod
    def footprint_local(self) -> list[tuple[float, float]]:
        """Corners (u, v) of the feature's footprint, counter-clockwise (m)."""

    @abstractmethod
    def add_geoms(self, spec: Any) -> None:
        """Add the feature's geoms (and their assets) to ``spec``, named ``common.name*``."""

    def surface_local_point(self, u: float, v: float) -> tuple[float, float, float]:
        """:meth:`surface_local` at one local point, as floats. Kinds override it with scalar
        arithmetic that gives the same numbers bit for bit (the simulator queries one point per
        tick, where numpy's per-call cost would dominate); this default evaluates the vectorised
        version on 0-d arrays."""
        h, gu, gv = self.surface_local(np.asarray(u, dtype=float), np.asarray(v, dtype=float))
        return float(h), float(gu), float(gv)

    def surface(self, x: np.ndarray, y: np.ndarray) -> Surface:
        """True top surface at world points (m)."""
        u, v = self.frame.to_local(x, y)
        h, gu, gv = self.surface_local(u, v)
        gx, gy = self.frame.gradient_to_world(gu, gv)
        return Surface(h, gx, gy)

    def surface_point(self, x: float, y: float) -> tuple[float, float, float]:
        """:meth:`surface` at one world point (m): (height m, dh/dx, dh/dy) as floats."""
        u, v = self.frame.to_local(x, y)
        h, gu, gv = self.surface_local_point(u, v)
        gx, gy = self.frame.gradient_to_world(gu, gv)
        return h, gx, gy

    def footprint(self) -> list[tuple[float, float]]:
        """Footprint corners in world xy (m)."""
        return [self.frame.to_world(u, v) for u, v in self.footprint_local()]

    def outline(self) -> list[Segment]:
        """Segments (world xy) where the surface may jump: the footprint boundary by default."""
        pts = self.footprint()
        return [(pts[i], pts[(i + 1) % len(pts)]) for i in range(len(pts))]

    def cliff_edges(self) -> list[Segment]:
        """Drop edges this feature declares (world xy); none unless the kind supports it."""
        return []


def rectangle_uv(u0: float, u1: float, half_width: float) -> list[tuple[float, float]]:
    """Counter-clockwise corners of the local rectangle u in [u0, u1], |v| <= half_width."""
    return [(u0, -half_width), (u1, -half_width), (u1, half_width), (u0, half_width)]


def inside_rectangle_point(u: float, v: float, u0: float, u1: float, half_width: float) -> bool:
    """:func:`inside_rectangle` for one point."""
    return u >= u0 and u <= u1 and abs(v) <= half_width


def inside_rectangle(
    u: np.ndarray, v: np.ndarray, u0: float, u1: float, half_width: float
) -> np.ndarray:
    """Mask of points with u in [u0, u1] and |v| <= half_width."""
    return (u >= u0) & (u <= u1) & (np.abs(v) <= half_width)
