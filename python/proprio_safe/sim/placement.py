"""Putting the robot on the terrain at reset: trunk along the terrain normal, nothing inside."""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence, Union

import mujoco
import numpy as np

from .model_index import Go1Indices

if TYPE_CHECKING:
    from .scene import Scene


def base_orientation(normal: Union[Sequence[float], np.ndarray], yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a trunk whose z axis is ``normal`` and whose x axis is the
    heading ``yaw`` (rad, about world z) projected onto the terrain plane."""
    z = np.asarray(normal, dtype=float)
    z = z / np.linalg.norm(z)
    heading = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    x = heading - float(heading @ z) * z
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.column_stack([x, y, z]).ravel())
    return quat


def _trunk_box_corners(model: mujoco.MjModel, data: mujoco.MjData, idx: Go1Indices) -> np.ndarray:
    """World positions of the bounding-box corners of the trunk's colliding geoms, (k, 3)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    corners = []
    for g in np.flatnonzero((model.geom_bodyid == idx.trunk_body) & idx.geom_falls):
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = centre + signs * half
        corners.append(data.geom_xpos[g] + local @ data.geom_xmat[g].reshape(3, 3).T)
    return np.concatenate(corners) if corners else np.zeros((0, 3))


def place_on_terrain(model: mujoco.MjModel, data: mujoco.MjData, idx: Go1Indices, scene: Scene,
                     joint_q: np.ndarray, x: float, y: float, yaw: float) -> None:
    """Set ``data.qpos`` (velocities untouched) so the robot at joint angles ``joint_q`` (12,)
    stands at (x, y) with heading ``yaw``, trunk aligned with the terrain normal there, raised until
    no foot sphere and no trunk bounding-box corner is inside the terrain and the lowest touches it.

    Clearance is measured along each point's local terrain normal (exact on planes)."""
    b = idx.base_qpos_adr
    data.qpos[b:b + 3] = (x, y, scene.height_at(x, y))
    data.qpos[b + 3:b + 7] = base_orientation(scene.normal_at(x, y), yaw)
    data.qpos[idx.qpos_adr] = joint_q
    mujoco.mj_kinematics(model, data)
    points = [(p, r) for p, r in zip(data.geom_xpos[idx.foot_geom], idx.foot_radius)]
    points += [(p, 0.0) for p in _trunk_box_corners(model, data, idx)]
    lift = -np.inf
    for p, r in points:
        n = np.asarray(scene.normal_at(p[0], p[1]), dtype=float)
        n_z = float(n[2] / np.linalg.norm(n))
        lift = max(lift, r / n_z - (p[2] - scene.height_at(p[0], p[1])))
    data.qpos[b + 2] += lift
