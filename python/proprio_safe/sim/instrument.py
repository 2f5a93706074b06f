"""Torque motors, onboard sensors and foot sites for any Go1 MJCF; adaptation of foreign Go1 models.

Every Go1 model the simulator runs goes through :func:`instrument_go1_spec`, which adds exactly what
an onboard Go1 has, with the names the adapter looks up:

- 12 ``<motor>`` actuators named ``FR_hip`` ... ``RL_calf``
  (:data:`~proprio_safe.lowlevel.MOTOR_NAMES`), gear 1, ``ctrlrange`` = +-(23.7, 23.7, 35.55) N m,
  ctrllimited;
- site ``imu`` (kept if the model has one, else added at the trunk origin) with sensors
  ``imu_quat`` (framequat), ``imu_gyro`` (gyro) and ``imu_acc`` (accelerometer, specific force);
- ``<joint>_pos`` / ``<joint>_vel`` (jointpos / jointvel) per joint;
- per foot a sphere site ``<leg>_foot_site`` at the foot centre, radius = foot radius + 5 mm, and a
  ``touch`` sensor ``<leg>_foot_force`` on it. MuJoCo's touch sensor sums the normal force of the
  contacts of the calf body whose contact point lies inside the site, i.e. the foot's normal force
  (N); the margin of 5 mm keeps soft, penetrating foot contacts inside the volume.

Foreign models (:func:`load_foreign_go1_spec`) must use the standard joint names
(``FR_hip_joint`` ...), a floating body named ``trunk`` (or ``base``) and a sphere foot per leg,
found as a geom named ``<leg>_foot`` or ``<leg>`` (menagerie style), or as the sphere geom nearest
to a site of those names. Their actuators, sensors and keyframes are removed (the keyframes would
no longer match the actuator count) and their own floor is removed (world geoms named ``floor``
and world planes), because the scene supplies the terrain. Their bodies, inertias, joint dynamics,
contact parameters and options are kept; the simulator sets only the timestep.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import List, Tuple, Union

import mujoco
import numpy as np

from ..errors import ProprioSafeError
from ..lowlevel import JOINT_NAMES, LEG_NAMES, MOTOR_NAMES, TORQUE_LIMITS

#: Model joint names in motor order (FR, FL, RR, RL x hip, thigh, calf).
JOINT_NAMES_MODEL = tuple(f"{leg}_{joint}_joint" for leg in LEG_NAMES for joint in JOINT_NAMES)
#: Body names accepted for the floating trunk.
TRUNK_BODY_NAMES = ("trunk", "base")
#: Extra radius of the foot touch site beyond the foot sphere (m).
TOUCH_SITE_MARGIN = 0.005

IMU_SITE = "imu"
SENSOR_QUAT, SENSOR_GYRO, SENSOR_ACC = "imu_quat", "imu_gyro", "imu_acc"


def joint_pos_sensor(joint: str) -> str:
    """Name of the jointpos sensor of ``joint``."""
    return f"{joint}_pos"


def joint_vel_sensor(joint: str) -> str:
    """Name of the jointvel sensor of ``joint``."""
    return f"{joint}_vel"


def foot_site(leg: str) -> str:
    """Name of the foot-centre touch site of ``leg``."""
    return f"{leg}_foot_site"


def foot_force_sensor(leg: str) -> str:
    """Name of the touch sensor of ``leg``."""
    return f"{leg}_foot_force"


class ModelAdaptError(ProprioSafeError, ValueError):
    """A Go1 MJCF lacks something the simulator needs (names the missing element)."""


@dataclass(frozen=True)
class FootGeom:
    """Where a foot sphere is: geom name and id, its body name, centre in the body frame (m),
    radius (m)."""

    geom: str
    geom_id: int
    body: str
    pos: np.ndarray
    radius: float


def find_trunk(spec: mujoco.MjSpec) -> mujoco.MjsBody:
    """The floating trunk body (named ``trunk`` or ``base``)."""
    for name in TRUNK_BODY_NAMES:
        body = spec.body(name)
        if body is not None:
            return body
    raise ModelAdaptError(
        f"model has no trunk body (expected a body named one of {TRUNK_BODY_NAMES})"
    )


def _check_joints(spec: mujoco.MjSpec) -> None:
    missing = [name for name in JOINT_NAMES_MODEL if spec.joint(name) is None]
    if missing:
        raise ModelAdaptError(
            f"model lacks the Go1 joints {missing} (expected {JOINT_NAMES_MODEL})"
        )


def _nearest_sphere_to_site(model: mujoco.MjModel, site_id: int) -> int:
    body = model.site_bodyid[site_id]
    sphere = mujoco.mjtGeom.mjGEOM_SPHERE
    spheres = [g for g in range(model.ngeom)
               if model.geom_bodyid[g] == body and model.geom_type[g] == sphere]
    if not spheres:
        return -1
    dist = [np.linalg.norm(model.geom_pos[g] - model.site_pos[site_id]) for g in spheres]
    return spheres[int(np.argmin(dist))]


def find_feet(model: mujoco.MjModel) -> List[FootGeom]:
    """Foot spheres of a compiled Go1 model, legs FR, FL, RR, RL (see module doc for the rules)."""
    feet = []
    for leg in LEG_NAMES:
        geom = -1
        for name in (f"{leg}_foot", leg):
            geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
            if geom >= 0:
                break
        if geom < 0:
            for name in (foot_site(leg), f"{leg}_foot", leg):
                site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
                if site >= 0:
                    geom = _nearest_sphere_to_site(model, site)
                    break
        if geom < 0 or model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_SPHERE:
            raise ModelAdaptError(
                f"leg {leg}: no foot sphere found (expected a sphere geom named '{leg}_foot' or "
                f"'{leg}', or a site of that name in a body holding a sphere geom)"
            )
        body = model.geom_bodyid[geom]
        feet.append(FootGeom(
            geom=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, geom) or "",
            geom_id=int(geom),
            body=mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body) or "",
            pos=model.geom_pos[geom].copy(),
            radius=float(model.geom_size[geom, 0]),
        ))
        if not feet[-1].body:
            raise ModelAdaptError(f"leg {leg}: the body holding the foot sphere has no name")
    return feet


def _add_foot_sites(spec: mujoco.MjSpec, feet: List[FootGeom]) -> None:
    for leg, foot in zip(LEG_NAMES, feet):
        site = spec.site(foot_site(leg))
        if site is None:
            site = spec.body(foot.body).add_site(name=foot_site(leg))
        elif site.parent.name != foot.body:
            raise ModelAdaptError(
                f"site {foot_site(leg)!r} is in body {site.parent.name!r}, expected {foot.body!r}"
            )
        site.type = mujoco.mjtGeom.mjGEOM_SPHERE
        site.size = (foot.radius + TOUCH_SITE_MARGIN, 0.0, 0.0)
        site.pos = foot.pos
        site.group = 4  # hidden in the default viewer groups


def _add_motors(spec: mujoco.MjSpec) -> None:
    for motor, joint, limit in zip(MOTOR_NAMES, JOINT_NAMES_MODEL, TORQUE_LIMITS):
        act = spec.add_actuator(name=motor, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_motor()
        act.gear = (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        act.ctrlrange = (-limit, limit)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _add_sensors(spec: mujoco.MjSpec) -> None:
    site = mujoco.mjtObj.mjOBJ_SITE
    spec.add_sensor(name=SENSOR_QUAT, type=mujoco.mjtSensor.mjSENS_FRAMEQUAT,
                    objtype=site, objname=IMU_SITE)
    spec.add_sensor(name=SENSOR_GYRO, type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=site, objname=IMU_SITE)
    spec.add_sensor(name=SENSOR_ACC, type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=site, objname=IMU_SITE)
    for joint in JOINT_NAMES_MODEL:
        spec.add_sensor(name=joint_pos_sensor(joint), type=mujoco.mjtSensor.mjSENS_JOINTPOS,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=joint)
    for joint in JOINT_NAMES_MODEL:
        spec.add_sensor(name=joint_vel_sensor(joint), type=mujoco.mjtSensor.mjSENS_JOINTVEL,
                        objtype=mujoco.mjtObj.mjOBJ_JOINT, objname=joint)
    for leg in LEG_NAMES:
        spec.add_sensor(name=foot_force_sensor(leg), type=mujoco.mjtSensor.mjSENS_TOUCH,
                        objtype=site, objname=foot_site(leg))


def instrument_go1_spec(spec: mujoco.MjSpec) -> mujoco.MjSpec:
    """Add the Go1 torque motors, onboard sensors, imu site and foot touch sites to ``spec``
    (in place; also returned). ``spec`` must have no actuators or sensors yet."""
    _check_joints(spec)
    if len(spec.actuators) or len(spec.sensors):
        raise ModelAdaptError(
            f"spec already has {len(spec.actuators)} actuators and {len(spec.sensors)} sensors "
            "(expected none; remove them first)"
        )
    trunk = find_trunk(spec)
    feet = find_feet(spec.compile())
    _add_foot_sites(spec, feet)
    if spec.site(IMU_SITE) is None:
        trunk.add_site(name=IMU_SITE, pos=(0.0, 0.0, 0.0))
    _add_motors(spec)
    _add_sensors(spec)
    return spec


def _remove_floor(spec: mujoco.MjSpec) -> Tuple[str, ...]:
    removed = []
    for geom in list(spec.worldbody.geoms):
        if geom.name == "floor" or geom.type == mujoco.mjtGeom.mjGEOM_PLANE:
            removed.append(geom.name)
            spec.delete(geom)
    for pair in list(spec.pairs):
        if pair.geomname1 in removed or pair.geomname2 in removed:
            spec.delete(pair)
    return tuple(removed)


def load_foreign_go1_spec(model_path: Union[str, os.PathLike]) -> mujoco.MjSpec:
    """Read a Go1 MJCF written elsewhere and make it a simulator model (see module doc):
    its actuators, sensors, keyframes and floor removed, then :func:`instrument_go1_spec`."""
    path = os.fspath(model_path)
    if not os.path.isfile(path):
        raise ModelAdaptError(f"model_path: {path!r} is not a file (expected a Go1 MJCF)")
    spec = mujoco.MjSpec.from_file(path)
    _check_joints(spec)
    trunk = find_trunk(spec)
    if not any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in trunk.joints):
        raise ModelAdaptError(f"body {trunk.name!r} has no free joint (expected a floating trunk)")
    for element in list(spec.actuators) + list(spec.sensors) + list(spec.keys):
        spec.delete(element)
    _remove_floor(spec)
    return instrument_go1_spec(spec)
