"""Standing still with joint PD: the simplest closed loop, used to check model and scenes.

The legs are held at the stand pose by the Go1 motor law with ``kp``/``kd``. Optionally a constant
feed-forward torque carries the robot's weight: at reset, the gravity direction read from the IMU
quaternion (proprioceptive) is balanced by the least-norm set of foot forces with zero net moment
about the centre of mass (the support forces of a rigid stand), mapped to joints by
``tau = -J^T f``. It keeps the joint sag, and with it the internal tangential foot forces, small.
"""

from __future__ import annotations

import os
import time
from typing import Any, Dict, Optional, Union

import mujoco
import numpy as np

from .._core import GRAVITY
from ..lowlevel import NUM_LEGS, LowState, MotorCommand
from .go1_model import pose_q
from .go1sim import Go1Sim
from .scene import Scene
from .sensors import SensorConfig

#: Default joint PD gains of the stand (N m/rad, N m s/rad).
STAND_KP = 70.0
STAND_KD = 2.5
#: The trunk height is sampled every this many ticks (50 Hz at 500 Hz control).
_HEIGHT_SAMPLE_TICKS = 10


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=float) / np.linalg.norm(q))
    return mat.reshape(3, 3)


def gravity_feedforward(sim: Go1Sim, joint_q: np.ndarray, state: LowState) -> np.ndarray:
    """Joint torques (12,) that carry the robot's weight at ``joint_q`` with the trunk orientation
    of ``state.quaternion``, from the model's kinematics and masses (no ground truth used)."""
    m = sim.model
    idx = sim.indices
    scratch = mujoco.MjData(m)
    b = idx.base_qpos_adr
    scratch.qpos[b:b + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # world frame = trunk frame
    scratch.qpos[idx.qpos_adr] = joint_q
    mujoco.mj_kinematics(m, scratch)
    mujoco.mj_comPos(m, scratch)
    com = scratch.subtree_com[idx.trunk_body]
    feet = scratch.geom_xpos[idx.foot_geom]
    mass = float(m.body_subtreemass[idx.trunk_body])
    up_body = _quat_to_mat(state.quaternion).T @ np.array([0.0, 0.0, 1.0])
    # rows: net force = m g up, net moment about the COM = 0; columns: the 4 foot forces
    a = np.zeros((6, 3 * NUM_LEGS))
    for leg in range(NUM_LEGS):
        r = feet[leg] - com
        a[:3, 3 * leg:3 * leg + 3] = np.eye(3)
        a[3:, 3 * leg:3 * leg + 3] = [[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]
    rhs = np.concatenate([mass * GRAVITY * up_body, np.zeros(3)])
    forces = np.linalg.lstsq(a, rhs, rcond=None)[0].reshape(NUM_LEGS, 3)
    tau = np.zeros(12)
    jacp = np.zeros((3, m.nv))
    for leg in range(NUM_LEGS):
        mujoco.mj_jacGeom(m, scratch, jacp, None, int(idx.foot_geom[leg]))
        dofs = idx.dof_adr[3 * leg:3 * leg + 3]
        tau[3 * leg:3 * leg + 3] = -jacp[:, dofs].T @ forces[leg]
    return tau


def run_stand(
    scene: Union[Scene, str] = "flat",
    seconds: float = 10.0,
    seed: int = 0,
    model_path: Union[str, os.PathLike, None] = None,
    *,
    kp: float = STAND_KP,
    kd: float = STAND_KD,
    feedforward: bool = True,
    sensors: Optional[SensorConfig] = None,
) -> Dict[str, Any]:
    """Stand still for ``seconds`` of simulated time under joint PD toward the stand pose.

    Returns a dict: ``fell`` (bool), ``fell_at_s`` (first tick :meth:`Go1Sim.fell` was true, or
    None), ``base_height_mean_m`` / ``base_height_min_m`` (trunk origin above the terrain below it,
    sampled at 50 Hz),
    ``base_xy_drift_m`` (horizontal distance of the trunk from where it started), ``sim_time_s``,
    ``scene``, ``max_abs_torque_nm`` (largest applied torque), ``wall_time_s`` and
    ``real_time_factor`` (sim time / wall time, including the stand loop itself).
    """
    if not (np.isfinite(seconds) and seconds > 0.0):
        raise ValueError(f"seconds: {seconds!r} (expected a finite duration > 0 in s)")
    sim = Go1Sim(scene, model_path=model_path, seed=seed, sensors=sensors)
    state = sim.reset(pose="stand")
    q_stand = pose_q("stand")
    cmd = MotorCommand.zeros()
    cmd.q[:] = q_stand
    cmd.kp[:] = kp
    cmd.kd[:] = kd
    if feedforward:
        cmd.tau[:] = gravity_feedforward(sim, q_stand, state)
    start = sim.truth()
    ticks = int(round(seconds / sim.control_dt))
    heights = []
    max_tau = 0.0
    fell_at: Optional[float] = None
    wall = time.perf_counter()
    for k in range(ticks):
        sim.step(cmd)
        max_tau = max(max_tau, float(np.max(np.abs(sim.applied_torque))))
        if fell_at is None and sim.fell():
            fell_at = sim.time
        if k % _HEIGHT_SAMPLE_TICKS == 0:
            heights.append(sim.truth().base_height_above_terrain)
    wall = time.perf_counter() - wall
    end = sim.truth()
    return {
        "fell": fell_at is not None,
        "fell_at_s": fell_at,
        "base_height_mean_m": float(np.mean(heights)),
        "base_height_min_m": float(np.min(heights)),
        "base_xy_drift_m": float(np.linalg.norm(end.base_pos[:2] - start.base_pos[:2])),
        "sim_time_s": sim.time,
        "scene": sim.scene.name,
        "max_abs_torque_nm": max_tau,
        "wall_time_s": wall,
        "real_time_factor": sim.time / wall,
    }
