"""Scenes as data: TOML terrain descriptions, their true height and their MuJoCo geometry.

A scene is a floor at z = 0 (unless removed) plus a list of features (ramps, boxes, stairs,
cliffs, seeded rough ground, ...). The true terrain height at a point is the maximum over the
floor and the top surfaces of the features covering it; the MuJoCo geoms built by
:meth:`Scene.add_to_spec` realise exactly that surface (see docs/scenes.md for the format).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional, Union

import mujoco
import numpy as np

from .terrain import Feature, Fields, SceneError, Segment, parse_feature
from .terrain.appearance import FLOOR_MATERIAL, add_light, add_materials
from .terrain.feature import read_friction
from .terrain.toml_io import dump_toml, read_toml

__all__ = ["Scene", "SceneError", "list_scenes", "load_scene", "scene_from_dict"]

SCENES_DIR = Path(__file__).with_name("scenes")

# Margin (m) added around the features' footprints (and the spawn) for Scene.bounds().
_BOUNDS_MARGIN = 1.5
# Half extent (m) of the modelled area around the spawn when a scene has no features.
_FLAT_HALF_EXTENT = 5.0
# The floor plane is drawn this far (m) beyond the bounds; its collision is infinite anyway.
_FLOOR_MARGIN = 1.0
_DEFAULT_FRICTION = (1.0, 0.005, 0.0001)

ArrayLike = Union[float, np.ndarray]


def _is_scalar(value: object) -> bool:
    """A Python (or numpy float64) number: queried through the scalar path."""
    return isinstance(value, (float, int))


@dataclass
class Scene:
    """A terrain scene.

    Attributes:
        name: scene name.
        source: file path or ``"builtin:NAME"`` (or ``"<dict>"``) the scene came from.
        spawn: robot base start (x, y in m, yaw in rad), on the ground at ``height_at(x, y)``.
        cliff_edges: declared drop edges ((x0, y0), (x1, y1)) in world m, in declaration order.
        description: free text from the file.
        features: the parsed terrain features.
        floor_friction: (sliding, torsional, rolling) friction of the floor, None if removed.
        explicit_bounds: ``bounds`` from the file, or None to derive them from the features.
        config: the normalised scene dict (all defaults filled in); ``to_toml`` writes it.
    """

    name: str
    source: str
    spawn: tuple[float, float, float]
    cliff_edges: list[Segment]
    description: str = ""
    features: list[Feature] = field(default_factory=list)
    floor_friction: Optional[tuple[float, float, float]] = _DEFAULT_FRICTION
    explicit_bounds: Optional[tuple[float, float, float, float]] = None
    config: dict[str, Any] = field(default_factory=dict)

    # ---- ground truth -----------------------------------------------------------------------
    def _top_surface(self, x: ArrayLike, y: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        h = np.full(xa.shape, 0.0 if self.floor_friction is not None else -np.inf)
        gx = np.zeros(xa.shape)
        gy = np.zeros(xa.shape)
        for feature in self.features:
            s = feature.surface(xa, ya)
            higher = s.height > h
            h = np.where(higher, s.height, h)
            gx = np.where(higher, s.grad_x, gx)
            gy = np.where(higher, s.grad_y, gy)
        no_ground = ~np.isfinite(h) | np.isnan(xa) | np.isnan(ya)
        return np.where(no_ground, np.nan, h), gx, gy

    def _top_surface_point(self, x: float, y: float) -> tuple[float, float, float]:
        """:meth:`_top_surface` at one point with float arithmetic (the same numbers; the
        simulator asks for one point per tick, where numpy's per-call cost would dominate)."""
        h = 0.0 if self.floor_friction is not None else -math.inf
        gx = gy = 0.0
        for feature in self.features:
            fh, fgx, fgy = feature.surface_point(x, y)
            if fh > h:
                h, gx, gy = fh, fgx, fgy
        if not math.isfinite(h) or math.isnan(x) or math.isnan(y):
            h = math.nan
        return h, gx, gy

    def height_at(self, x: ArrayLike, y: ArrayLike) -> ArrayLike:
        """True terrain height (m) at world (x, y) (m); vectorised, broadcasting x and y.

        NaN where no ground exists (only possible when the scene removes the floor) and for NaN
        inputs. At a vertical face the height is that of the top surface of the higher side.
        """
        if _is_scalar(x) and _is_scalar(y):
            return self._top_surface_point(float(x), float(y))[0]
        h, _, _ = self._top_surface(x, y)
        return float(h) if h.ndim == 0 else h

    def normal_at(self, x: ArrayLike, y: ArrayLike) -> np.ndarray:
        """True unit surface normal (world frame, z > 0), shape (3,) or (..., 3)."""
        if _is_scalar(x) and _is_scalar(y):
            hp, gxp, gyp = self._top_surface_point(float(x), float(y))
            n = np.array([-gxp, -gyp, 1.0])
            n /= np.linalg.norm(n, axis=-1, keepdims=True)
            if math.isnan(hp):
                n[:] = np.nan
            return n
        h, gx, gy = self._top_surface(x, y)
        n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        n[np.isnan(h)] = np.nan
        return n

    def spawn_position(self) -> tuple[float, float, float]:
        """Spawn point on the ground: (x, y, height_at(x, y)) in m."""
        x, y, _ = self.spawn
        return x, y, float(self.height_at(x, y))

    def edge_segments(self) -> list[Segment]:
        """Footprint outlines (world xy) of all features: where the height may jump (m)."""
        return [seg for feature in self.features for seg in feature.outline()]

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the modelled area (m)."""
        if self.explicit_bounds is not None:
            return self.explicit_bounds
        x, y, _ = self.spawn
        if not self.features:
            e = _FLAT_HALF_EXTENT
            return x - e, x + e, y - e, y + e
        pts = np.array([p for f in self.features for p in f.footprint()] + [(x, y)])
        lo = pts.min(axis=0) - _BOUNDS_MARGIN
        hi = pts.max(axis=0) + _BOUNDS_MARGIN
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])

    # ---- MuJoCo -------------------------------------------------------------------------------
    def add_to_spec(self, spec: mujoco.MjSpec) -> None:
        """Add the terrain to ``spec.worldbody``: floor, feature geoms, materials, light.

        All geoms are named ``terrain_*`` and collide (contype = conaffinity = 1, condim 3)
        with their configured friction.
        """
        add_materials(spec)
        xmin, xmax, ymin, ymax = self.bounds()
        if self.floor_friction is not None:
            spec.worldbody.add_geom(
                name="terrain_floor",
                type=mujoco.mjtGeom.mjGEOM_PLANE,
                pos=[0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 0.0],
                size=[
                    0.5 * (xmax - xmin) + _FLOOR_MARGIN,
                    0.5 * (ymax - ymin) + _FLOOR_MARGIN,
                    0.05,
                ],
                material=FLOOR_MATERIAL,
                contype=1,
                conaffinity=1,
                condim=3,
                friction=list(self.floor_friction),
                castshadow=False,  # a floor shadows nothing; this avoids shadow acne on it
            )
        for feature in self.features:
            feature.add_geoms(spec)
        top = max(
            [0.0]
            + [float(np.nanmax(self.height_at(*np.array(f.footprint()).T))) for f in self.features]
        )
        add_light(spec, top + 5.0)

    def world_spec(self) -> mujoco.MjSpec:
        """A spec holding only this scene's world (model name ``scene_<name>``)."""
        spec = mujoco.MjSpec()
        spec.modelname = f"scene_{self.name}"
        spec.visual.headlight.ambient = [0.25, 0.25, 0.25]
        spec.visual.headlight.diffuse = [0.35, 0.35, 0.35]
        spec.visual.headlight.specular = [0.0, 0.0, 0.0]
        self.add_to_spec(spec)
        return spec

    def to_mjcf(self) -> str:
        """Standalone MJCF of the world alone (``spec.to_xml()`` of :meth:`world_spec`)."""
        spec = self.world_spec()
        spec.compile()
        return spec.to_xml()

    # ---- serialisation ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The normalised scene dict (defaults filled in); ``scene_from_dict`` rebuilds it."""
        return _deep_copy(self.config)

    def to_toml(self) -> str:
        """The normalised scene as TOML text; ``load_scene`` on it rebuilds the same scene."""
        return dump_toml(self.config)


def _deep_copy(v: Any) -> Any:
    if isinstance(v, dict):
        return {k: _deep_copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_deep_copy(x) for x in v]
    return v


def _read_floor(fields: Fields, friction: tuple[float, float, float]) -> Optional[tuple]:
    fields.declare("floor")
    if not fields.has("floor"):
        fields.values["floor"] = True
        return friction
    raw = fields.raw("floor")
    if isinstance(raw, bool):
        fields.values["floor"] = raw
        return friction if raw else None
    if not isinstance(raw, dict):
        raise fields.error("floor", "true, false or a table {friction = ...}", raw)
    floor = fields.table("floor")
    assert floor is not None  # has("floor") is true
    floor_friction = read_friction(floor, "friction", friction)
    floor.finish()
    fields.values["floor"] = floor.values
    return floor_friction


def scene_from_dict(d: dict, source: str = "<dict>") -> Scene:
    """Build and validate a scene from a dict with the TOML file's structure.

    Raises:
        SceneError: naming ``source``, the key and what was expected.
    """
    top = Fields(d, "", source)
    name = top.string("name")
    description = top.string("description", "")
    friction = read_friction(top, "friction", _DEFAULT_FRICTION[0])
    floor_friction = _read_floor(top, friction)

    spawn_fields = top.table("spawn")
    if spawn_fields is None:
        spawn = (0.0, 0.0, 0.0)
        top.values["spawn"] = {"x": 0.0, "y": 0.0, "yaw_deg": 0.0}
    else:
        sx = spawn_fields.number("x")
        sy = spawn_fields.number("y")
        yaw_deg = spawn_fields.number("yaw_deg", 0.0, lo=-360.0, hi=360.0)
        spawn_fields.finish()
        spawn = (sx, sy, math.radians(yaw_deg))
        top.values["spawn"] = spawn_fields.values

    explicit_bounds = None
    top.declare("bounds")
    if top.has("bounds"):
        b = top.vec("bounds", 4, what="[xmin, xmax, ymin, ymax] in m")
        if not (b[0] < b[1] and b[2] < b[3]):
            raise top.error(
                "bounds", "[xmin, xmax, ymin, ymax] with xmin < xmax, ymin < ymax", list(b)
            )
        explicit_bounds = b

    raw_features = top.raw("feature", [])
    if not isinstance(raw_features, list):
        raise top.error("feature", "an array of tables ([[feature]] sections)", raw_features)
    features: list[Feature] = []
    normalised: list[dict[str, Any]] = []
    names: set[str] = set()
    for i, table in enumerate(raw_features):
        feature, values = parse_feature(table, i, source, friction)
        if feature.common.name in names:
            raise SceneError(
                f"{source}: feature[{i}].name: expected a unique name, got "
                f"{feature.common.name!r} (already used)"
            )
        names.add(feature.common.name)
        features.append(feature)
        normalised.append(values)
    top.finish()

    config = dict(top.values)
    config["feature"] = normalised
    scene = Scene(
        name=name,
        source=source,
        spawn=spawn,  # type: ignore[arg-type]
        cliff_edges=[edge for f in features for edge in f.cliff_edges()],
        description=description,
        features=features,
        floor_friction=floor_friction,
        explicit_bounds=explicit_bounds,  # type: ignore[arg-type]
        config=config,
    )
    if not math.isfinite(scene.height_at(spawn[0], spawn[1])):
        raise SceneError(
            f"{source}: spawn: expected a point on the terrain, got x = {spawn[0]:g}, "
            f"y = {spawn[1]:g} (no ground there)"
        )
    return scene


def list_scenes() -> list[str]:
    """Names of the built-in scenes (sorted)."""
    return sorted(p.stem for p in SCENES_DIR.glob("*.toml"))


def _looks_like_path(name: str) -> bool:
    return name.endswith(".toml") or os.sep in name or (os.altsep is not None and os.altsep in name)


def load_scene(name_or_path: Union[str, os.PathLike]) -> Scene:
    """Load a built-in scene by name (see :func:`list_scenes`) or a scene TOML file by path.

    Raises:
        SceneError: unknown built-in name (listing the available ones), unreadable or malformed
            file, or invalid content (naming the file and key).
    """
    if isinstance(name_or_path, os.PathLike) or _looks_like_path(str(name_or_path)):
        path = Path(name_or_path)
        return scene_from_dict(read_toml(path), str(path))
    name = str(name_or_path)
    path = SCENES_DIR / f"{name}.toml"
    if not path.is_file():
        raise SceneError(
            f"builtin:{name}: unknown scene; expected one of {list_scenes()} "
            "or a path to a .toml file"
        )
    scene = scene_from_dict(read_toml(path), f"builtin:{name}")
    if scene.name != name:
        raise SceneError(
            f"builtin:{name}: name: expected {name!r} (the file name), got {scene.name!r}"
        )
    return scene
