"""The MuJoCo simulator adapter: Go1 ``MotorCommand`` in, Go1 ``LowState`` out, ground truth apart.

One :meth:`Go1Sim.step` is one control tick (``control_dt``, 2 ms by default, as the Go1 SDK).
Within it, every physics substep (``physics_dt``) applies the Go1 motor law to the current joint
state, as the motor drivers do at a rate much higher than the control loop. The returned
``LowState`` is read from the model's sensors after the last substep (an ``mj_forward`` refreshes
them), plus the sensor model of :mod:`proprio_safe.sim.sensors`.
"""

from __future__ import annotations

import math
import os
from typing import Optional, Union

import mujoco
import numpy as np

from ..lowlevel import NUM_LEGS, NUM_MOTORS, LowLevelError, LowState, MotorCommand, motor_law
from .go1_model import POSES, build_model, pose_q
from .model_index import Go1Indices
from .placement import place_on_terrain
from .scene import Scene, load_scene
from .sensors import SensorConfig, SensorModel
from .truth import GroundTruth

#: fell(): trunk roll or pitch beyond this is a fall (rad).
FALL_TILT_RAD = math.radians(60.0)
#: fell(): trunk origin closer than this to the terrain below it is a fall (m).
FALL_MIN_HEIGHT_M = 0.12
#: The fall check reuses the terrain height under the trunk while the trunk has moved less than
#: this horizontally, m: evaluating the scene's surface costs ~90 us, most of a tick's Python
#: time, and within 2 mm it changes by < 1 mm on a 20 deg ramp (at a cliff edge the drop is seen
#: at most 2 mm late).
FALL_HEIGHT_REUSE_M = 0.002


def _check_dt(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise ValueError(f"{name}: {value!r} (expected a finite time step > 0 in s)")
    return float(value)


def _roll_pitch(quat: np.ndarray) -> tuple:
    w, x, y, z = quat
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    return roll, pitch


_DIVERGENCE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                        mujoco.mjtWarning.mjWARN_BADQACC)


class SimulationDivergedError(RuntimeError):
    """MuJoCo reported a non-finite or huge state and reset it: the run is invalid."""


class Go1Sim:
    """A simulated Go1 on a scene.

    Args:
        scene: a :class:`Scene` or a scene name / TOML path for :func:`load_scene`.
        model_path: None for the Go1 model written here, or a Go1 MJCF to adapt
            (see :func:`~proprio_safe.sim.instrument.load_foreign_go1_spec`).
        seed: seed of every random draw (sensor noise, biases, pseudo-contacts).
        sensors: sensor model parameters (default :class:`SensorConfig`).
        control_dt: time advanced per :meth:`step`, s.
        physics_dt: MuJoCo timestep, s; ``control_dt`` must be a whole multiple of it.
    """

    def __init__(
        self,
        scene: Union[Scene, str, os.PathLike] = "flat",
        *,
        model_path: Union[str, os.PathLike, None] = None,
        seed: int = 0,
        sensors: Optional[SensorConfig] = None,
        control_dt: float = 0.002,
        physics_dt: float = 0.001,
    ) -> None:
        control_dt = _check_dt("control_dt", control_dt)
        physics_dt = _check_dt("physics_dt", physics_dt)
        ratio = control_dt / physics_dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ValueError(
                f"control_dt / physics_dt: {control_dt:g} / {physics_dt:g} = {ratio:g} "
                "(expected a whole number >= 1)"
            )
        self._substeps = int(round(ratio))
        self._control_dt = control_dt
        self._scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self._model = build_model(self._scene, model_path)
        self._model.opt.timestep = physics_dt
        self._data = mujoco.MjData(self._model)
        self._idx = Go1Indices.from_model(self._model)
        self._sensors = SensorModel(sensors if sensors is not None else SensorConfig(), seed)
        self._seed = seed
        self._applied_tau = np.zeros(NUM_MOTORS)
        self._wireless_remote = bytes(40)
        self._force6 = np.zeros(6)
        self.reset()

    # ---- properties ---------------------------------------------------------------------------
    @property
    def model(self) -> mujoco.MjModel:
        """The compiled MuJoCo model."""
        return self._model

    @property
    def data(self) -> mujoco.MjData:
        """The MuJoCo data (state); writing to it is allowed for tests and perturbations."""
        return self._data

    @property
    def time(self) -> float:
        """Simulation time, s."""
        return float(self._data.time)

    @property
    def scene(self) -> Scene:
        """The scene the robot is on."""
        return self._scene

    @property
    def indices(self) -> Go1Indices:
        """Index arrays of the Go1 in :attr:`model`."""
        return self._idx

    @property
    def control_dt(self) -> float:
        """Time advanced per :meth:`step`, s."""
        return self._control_dt

    @property
    def seed(self) -> int:
        """Seed of the current episode."""
        return self._seed

    @property
    def applied_torque(self) -> np.ndarray:
        """Ground truth: joint torques of the last physics substep, N m, (12,) (a copy)."""
        return self._applied_tau.copy()

    @property
    def wireless_remote(self) -> bytes:
        """The 40 remote bytes reported in every LowState (default all zero)."""
        return self._wireless_remote

    @wireless_remote.setter
    def wireless_remote(self, value: bytes) -> None:
        if not isinstance(value, (bytes, bytearray)) or len(value) != 40:
            raise LowLevelError(f"wireless_remote: got {value!r}, expected 40 bytes")
        self._wireless_remote = bytes(value)

    # ---- episode ------------------------------------------------------------------------------
    def reset(self, *, pose: str = "stand", seed: Optional[int] = None) -> LowState:
        """Start an episode: robot at ``scene.spawn`` in ``pose`` (one of :data:`POSES`), trunk
        aligned with the terrain normal there and resting on the terrain, zero velocity, time 0.

        ``seed`` replaces the episode seed; without it the current seed is reused, so every
        episode with the same seed and commands is identical.
        """
        if pose not in POSES:
            raise ValueError(f"pose: {pose!r} is not a known pose (expected one of {POSES})")
        if seed is not None:
            self._seed = seed
        mujoco.mj_resetData(self._model, self._data)
        x, y, yaw = self._scene.spawn
        place_on_terrain(self._model, self._data, self._idx, self._scene, pose_q(pose), x, y, yaw)
        mujoco.mj_forward(self._model, self._data)
        self._sensors.reset(self._seed)
        self._applied_tau = np.zeros(NUM_MOTORS)
        self._terrain_below = (math.nan, math.nan, math.nan)
        return self._observe()

    def step(self, cmd: MotorCommand) -> LowState:
        """Advance one control tick under ``cmd`` and return the new LowState.

        The command is validated first; a bad one raises :class:`LowLevelError` and nothing is
        applied. Each physics substep applies ``motor_law(cmd, q, dq)`` (clamped to the torque
        limits) at the current joint state. Raises :class:`SimulationDivergedError` if MuJoCo had to
        reset a diverged state (instead of returning readings of the reset state).
        """
        cmd.validate()
        m, d, idx = self._model, self._data, self._idx
        tau = self._applied_tau
        for _ in range(self._substeps):
            tau = motor_law(cmd, d.qpos[idx.qpos_adr], d.qvel[idx.dof_adr])
            d.ctrl[idx.actuator] = tau
            mujoco.mj_step(m, d)
        self._applied_tau = tau
        mujoco.mj_forward(m, d)
        if any(d.warning[w].number for w in _DIVERGENCE_WARNINGS):
            raise SimulationDivergedError(
                f"physics diverged at t = {d.time:.4f} s (MuJoCo found a non-finite or huge "
                "position, velocity or acceleration and reset the state); call reset()"
            )
        return self._observe()

    def _observe(self) -> LowState:
        raw = self._data.sensordata[self._idx.sensor]
        return self._sensors.observe(raw, self._applied_tau, self._data.time, self._wireless_remote)

    # ---- ground truth -------------------------------------------------------------------------
    def _foot_contacts(self) -> tuple:
        """(contact (4,) bool, force of the terrain on each foot, world frame (4, 3) N)."""
        m, d, idx = self._model, self._data, self._idx
        contact = np.zeros(NUM_LEGS, dtype=bool)
        force = np.zeros((NUM_LEGS, 3))
        if d.ncon == 0:
            return contact, force
        g1, g2 = d.contact.geom1, d.contact.geom2
        leg1, leg2 = idx.geom_foot_leg[g1], idx.geom_foot_leg[g2]
        terr1, terr2 = idx.geom_is_terrain[g1], idx.geom_is_terrain[g2]
        for i in np.flatnonzero(((leg1 >= 0) & terr2) | ((leg2 >= 0) & terr1)):
            foot_is_second = leg2[i] >= 0
            leg = leg2[i] if foot_is_second else leg1[i]
            mujoco.mj_contactForce(m, d, int(i), self._force6)
            # force in the contact frame acts on geom2 along +normal; rows of frame are the axes
            f_world = d.contact.frame[i].reshape(3, 3).T @ self._force6[:3]
            force[leg] += f_world if foot_is_second else -f_world
            contact[leg] = True
        return contact, force

    def truth(self) -> GroundTruth:
        """Exact state now (for scoring and tests only; never feed it to the controller)."""
        d, idx = self._data, self._idx
        b, v = idx.base_qpos_adr, idx.base_dof_adr
        base_pos = d.qpos[b:b + 3].copy()
        contact, force = self._foot_contacts()
        return GroundTruth(
            time_s=float(d.time),
            base_pos=base_pos,
            base_quat=d.qpos[b + 3:b + 7].copy(),
            base_lin_vel_world=d.qvel[v:v + 3].copy(),
            base_ang_vel_body=d.qvel[v + 3:v + 6].copy(),
            foot_pos_world=d.geom_xpos[idx.foot_geom].copy(),
            foot_contact=contact,
            foot_force_world=force,
            terrain_height_under_base=float(self._scene.height_at(base_pos[0], base_pos[1])),
            applied_torque=self._applied_tau.copy(),
            pseudo_contact=self._sensors.pseudo_active.copy(),
        )

    def fell(self) -> bool:
        """True if a trunk, hip or thigh geom touches the terrain, |roll| or |pitch| exceeds
        60 deg, or the trunk origin is less than 0.12 m above the terrain below it (or there is
        no terrain below it)."""
        d, idx = self._data, self._idx
        if d.ncon:
            g1, g2 = d.contact.geom1, d.contact.geom2
            hit = (idx.geom_falls[g1] & idx.geom_is_terrain[g2]) | (
                idx.geom_falls[g2] & idx.geom_is_terrain[g1])
            if hit.any():
                return True
        b = idx.base_qpos_adr
        roll, pitch = _roll_pitch(d.qpos[b + 3:b + 7])
        if abs(roll) > FALL_TILT_RAD or abs(pitch) > FALL_TILT_RAD:
            return True
        x, y = float(d.qpos[b]), float(d.qpos[b + 1])
        cx, cy, ground = self._terrain_below
        if not math.hypot(x - cx, y - cy) < FALL_HEIGHT_REUSE_M:
            ground = float(self._scene.height_at(x, y))
            self._terrain_below = (x, y, ground)
        height = d.qpos[b + 2] - ground
        return not bool(height >= FALL_MIN_HEIGHT_M)  # a NaN height (no ground) is a fall
