"""Terrain features of scenes: parsing, true surface height and MuJoCo geometry, one kind a module.

Kinds: ``box`` (platforms), ``cliff`` (a box plateau with declared drop edges), ``ramp``,
``profile`` (piecewise slopes), ``stairs`` and ``rough`` (seeded heightfield).
"""

from __future__ import annotations

from typing import Any

from .box import BoxFeature
from .cliff import CliffFeature
from .errors import SceneError
from .feature import Feature, Segment, Surface, read_common
from .fields import Fields
from .profile import ProfileFeature, RampFeature
from .rough import RoughFeature
from .stairs import StairsFeature

FEATURE_KINDS: dict[str, type[Feature]] = {
    cls.kind: cls
    for cls in (BoxFeature, CliffFeature, RampFeature, ProfileFeature, StairsFeature, RoughFeature)
}


def parse_feature(
    table: Any, index: int, source: str, default_friction: tuple[float, float, float]
) -> tuple[Feature, dict[str, Any]]:
    """Parse one ``[[feature]]`` table; returns the feature and its normalised table."""
    fields = Fields(table, f"feature[{index}]", source)
    kind = fields.string("kind", choices=sorted(FEATURE_KINDS))
    common = read_common(fields, index, kind, default_friction)
    feature = FEATURE_KINDS[kind].parse(fields, common)  # type: ignore[attr-defined]
    fields.finish()
    return feature, fields.values


__all__ = [
    "FEATURE_KINDS",
    "Feature",
    "Fields",
    "SceneError",
    "Segment",
    "Surface",
    "parse_feature",
]
