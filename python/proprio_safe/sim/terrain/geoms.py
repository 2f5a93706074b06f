"""Adding terrain geoms to a MuJoCo spec with the contact settings every terrain geom shares."""

from __future__ import annotations

from typing import Any, Sequence

import mujoco
import numpy as np

from .feature import Common
from .frame import PlanarFrame


def _apply_common(geom: Any, common: Common, material: str) -> None:
    geom.contype = 1
    geom.conaffinity = 1
    geom.condim = 3
    geom.friction = list(common.friction)
    if common.rgba is not None:
        geom.rgba = list(common.rgba)
    else:
        geom.material = material


def add_box(
    spec: Any,
    name: str,
    common: Common,
    material: str,
    frame: PlanarFrame,
    u_range: tuple[float, float],
    half_width: float,
    z_range: tuple[float, float],
) -> None:
    """Box spanning local u in ``u_range``, |v| <= half_width, z in ``z_range`` (m)."""
    u0, u1 = u_range
    z0, z1 = z_range
    cx, cy = frame.to_world(0.5 * (u0 + u1), 0.0)
    geom = spec.worldbody.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[0.5 * (u1 - u0), half_width, 0.5 * (z1 - z0)],
        pos=[cx, cy, 0.5 * (z0 + z1)],
        quat=frame.quat,
    )
    _apply_common(geom, common, material)


def add_prism(
    spec: Any,
    name: str,
    common: Common,
    material: str,
    frame: PlanarFrame,
    profile_uz: Sequence[tuple[float, float]],
    half_width: float,
) -> None:
    """Convex polygon ``profile_uz`` (local u, z in m) extruded over |v| <= half_width.

    MuJoCo collides with the convex hull of a mesh, so the profile must be convex.
    """
    verts = []
    for v in (-half_width, half_width):
        for u, z in profile_uz:
            verts.extend([u, v, z])
    mesh_name = name + "_mesh"
    spec.add_mesh(name=mesh_name, uservert=verts)
    geom = spec.worldbody.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=mesh_name,
        pos=[frame.x, frame.y, 0.0],
        quat=frame.quat,
    )
    _apply_common(geom, common, material)


def add_hfield(
    spec: Any,
    name: str,
    common: Common,
    material: str,
    frame: PlanarFrame,
    normalized: np.ndarray,
    half_size: tuple[float, float],
    z_min: float,
    z_range: float,
    base_depth: float,
) -> None:
    """Heightfield centred at the frame origin.

    ``normalized`` (nrow, ncol), row index along local v and column along local u, holds values
    in [0, 1] with min 0 and max 1 (MuJoCo rescales user data to that range, which then is the
    identity). Height of a grid node = ``z_min + z_range * normalized``.
    """
    nrow, ncol = normalized.shape
    hfield_name = name + "_hfield"
    hf = spec.add_hfield(
        name=hfield_name,
        nrow=nrow,
        ncol=ncol,
        size=[half_size[0], half_size[1], z_range, base_depth],
    )
    hf.userdata = normalized.astype(np.float32).ravel().tolist()
    geom = spec.worldbody.add_geom(
        name=name,
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname=hfield_name,
        pos=[frame.x, frame.y, z_min],
        quat=frame.quat,
    )
    _apply_common(geom, common, material)
