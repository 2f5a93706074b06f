"""Where things are in a compiled Go1 model: index arrays looked up by name once, used per tick."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..lowlevel import LEG_NAMES, MOTOR_NAMES
from .instrument import (
    IMU_SITE,
    JOINT_NAMES_MODEL,
    SENSOR_ACC,
    SENSOR_GYRO,
    SENSOR_QUAT,
    TRUNK_BODY_NAMES,
    ModelAdaptError,
    find_feet,
    foot_force_sensor,
    foot_site,
    joint_pos_sensor,
    joint_vel_sensor,
)
from .sensors import RAW_SIZE


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise ModelAdaptError(f"model has no {obj.name[6:].lower()} named {name!r}")
    return i


def _sensor_span(model: mujoco.MjModel, name: str) -> np.ndarray:
    s = _id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
    adr = model.sensor_adr[s]
    return np.arange(adr, adr + model.sensor_dim[s])


@dataclass(frozen=True)
class Go1Indices:
    """Index arrays into a compiled Go1 model, motor order FR, FL, RR, RL x hip, thigh, calf.

    Attributes:
        qpos_adr, dof_adr, actuator: (12,) joint qpos / dof addresses and actuator ids per motor.
        sensor: (38,) sensordata indices in the ``sensors.RAW_*`` layout.
        base_qpos_adr, base_dof_adr: addresses of the trunk's free joint.
        trunk_body, imu_site: ids.
        foot_geom, foot_site, foot_body: (4,) ids; foot_radius (4,) m.
        geom_is_terrain: (ngeom,) geoms of the world body.
        geom_falls: (ngeom,) colliding geoms of trunk, hip and thigh bodies (a fall if they touch).
        geom_foot_leg: (ngeom,) leg index of foot geoms, -1 elsewhere.
    """

    qpos_adr: np.ndarray
    dof_adr: np.ndarray
    actuator: np.ndarray
    sensor: np.ndarray
    base_qpos_adr: int
    base_dof_adr: int
    trunk_body: int
    imu_site: int
    foot_geom: np.ndarray
    foot_site: np.ndarray
    foot_body: np.ndarray
    foot_radius: np.ndarray
    geom_is_terrain: np.ndarray
    geom_falls: np.ndarray
    geom_foot_leg: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> Go1Indices:
        """Look every index up by name; raises ModelAdaptError naming what is missing."""
        jnt = [_id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name in JOINT_NAMES_MODEL]
        act = [_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in MOTOR_NAMES]
        for a, j, name in zip(act, jnt, MOTOR_NAMES):
            if model.actuator_trnid[a, 0] != j:
                raise ModelAdaptError(
                    f"actuator {name!r} does not drive joint {model.joint(j).name!r}"
                )
        sensor = np.concatenate(
            [_sensor_span(model, SENSOR_QUAT), _sensor_span(model, SENSOR_GYRO),
             _sensor_span(model, SENSOR_ACC)]
            + [_sensor_span(model, joint_pos_sensor(n)) for n in JOINT_NAMES_MODEL]
            + [_sensor_span(model, joint_vel_sensor(n)) for n in JOINT_NAMES_MODEL]
            + [_sensor_span(model, foot_force_sensor(leg)) for leg in LEG_NAMES]
        )
        if sensor.size != RAW_SIZE:
            raise ModelAdaptError(f"Go1 sensors span {sensor.size} values (expected {RAW_SIZE})")
        trunk = next(i for i in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n)
                                 for n in TRUNK_BODY_NAMES) if i >= 0)
        free = [j for j in range(model.njnt) if model.jnt_bodyid[j] == trunk
                and model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if not free:
            raise ModelAdaptError("trunk has no free joint (expected a floating trunk)")
        feet = find_feet(model)
        foot_geom = np.array([f.geom_id for f in feet])
        # trunk, hips and thighs: the bodies of the trunk and of the hip and thigh joints
        fall_bodies = {trunk} | {int(model.jnt_bodyid[j]) for k, j in enumerate(jnt) if k % 3 < 2}
        colliding = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
        geom_falls = np.isin(model.geom_bodyid, list(fall_bodies)) & colliding
        geom_foot_leg = np.full(model.ngeom, -1)
        geom_foot_leg[foot_geom] = np.arange(len(LEG_NAMES))
        return cls(
            qpos_adr=model.jnt_qposadr[jnt].copy(),
            dof_adr=model.jnt_dofadr[jnt].copy(),
            actuator=np.array(act),
            sensor=sensor,
            base_qpos_adr=int(model.jnt_qposadr[free[0]]),
            base_dof_adr=int(model.jnt_dofadr[free[0]]),
            trunk_body=trunk,
            imu_site=_id(model, mujoco.mjtObj.mjOBJ_SITE, IMU_SITE),
            foot_geom=foot_geom,
            foot_site=np.array([_id(model, mujoco.mjtObj.mjOBJ_SITE, foot_site(leg))
                                for leg in LEG_NAMES]),
            foot_body=model.geom_bodyid[foot_geom].copy(),
            foot_radius=np.array([f.radius for f in feet]),
            geom_is_terrain=(model.geom_bodyid == 0) & colliding,
            geom_falls=geom_falls,
            geom_foot_leg=geom_foot_leg,
        )
