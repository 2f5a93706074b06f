"""The MuJoCo simulator adapter: Go1 ``MotorCommand`` in, Go1 ``LowState`` out, ground truth apart.

One :meth:`Go1Sim.step` is one control tick (``control_dt``, 2 ms by default, as the Go1 SDK).
Within it, every physics substep (``physics_dt``) applies the Go1 motor law to the current joint
state, as the motor drivers do at a rate much higher than the control loop. The returned
``LowState`` is read from the model's sensors after the last substep (an ``mj_forward`` refreshes
them), plus the sensor model of :mod:`proprio_safe.sim.sensors`.

The tick runs every control period, so its numerics run in the core (``_core.MotorLaw``,
``_core.ContactClassifier``, reading and writing MuJoCo's arrays in place) and its Python part
is a few calls. Its results are the same, bit for bit, as the plain formulation: motor law
:func:`~proprio_safe.lowlevel.motor_law` then ``mj_step`` per substep, then ``mj_forward``.
The first substep of a tick starts from the state the previous tick's ``mj_forward`` has just
evaluated, so it runs only ``mj_step2`` (the stages that depend on the new torques, and the
integration) unless the state was written in between.
"""

from __future__ import annotations

import math
import os
from typing import Optional, Union

import mujoco
import numpy as np

from .. import _core
from ..errors import ProprioSafeError
from ..lowlevel import (
    MODE_SERVO,
    NUM_LEGS,
    NUM_MOTORS,
    TORQUE_LIMITS,
    LowLevelError,
    LowState,
    MotorCommand,
)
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


_DIVERGENCE_WARNINGS = tuple(int(w) for w in (mujoco.mjtWarning.mjWARN_BADQPOS,
                                              mujoco.mjtWarning.mjWARN_BADQVEL,
                                              mujoco.mjtWarning.mjWARN_BADQACC))
def _span(indices: np.ndarray) -> Union[slice, np.ndarray]:
    """A slice for consecutive increasing indices (numpy then returns views), else the indices."""
    idx = np.asarray(indices)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx


class SimulationDivergedError(ProprioSafeError, RuntimeError):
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
        self._init_tick_buffers()
        self.reset()

    def _init_tick_buffers(self) -> None:
        d, idx = self._data, self._idx
        # MuJoCo's arrays (d keeps its buffers for its lifetime); the kernels index them with
        # the model's indices, so a foreign model's order needs no gathering.
        self._qpos, self._qvel, self._ctrl = d.qpos, d.qvel, d.ctrl
        self._act_span, self._sensor_span = _span(idx.actuator), _span(idx.sensor)
        self._raw_view = d.sensordata[self._sensor_span] if isinstance(
            self._sensor_span, slice) else None
        self._warnings = d.warning.number  # a view: MuJoCo's warning counters
        # the command of the current tick, validated, and the motor law at the physics rate
        self._law = _core.MotorLaw(idx.qpos_adr.tolist(), idx.dof_adr.tolist(),
                                   idx.actuator.tolist(), TORQUE_LIMITS)
        # bound once: a substep then converts no array, and the law also remembers the state
        # mj_forward last evaluated (compared bit for bit)
        self._law.bind(self._qpos, self._qvel, self._ctrl)
        self._contacts = _core.ContactClassifier(idx.geom_is_terrain.tolist(),
                                                 idx.geom_falls.tolist(),
                                                 idx.foot_geom.tolist(), int(idx.base_qpos_adr))
        self._foot_leg = {int(g): leg for leg, g in enumerate(idx.foot_geom.tolist())}
        self._geom_terrain = idx.geom_is_terrain.tolist()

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
        self._remember_evaluated()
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

        Writing ``data.qpos`` / ``data.qvel`` between ticks is detected (the tick then starts
        with a full ``mj_step``); after changing the *model* between ticks, call
        ``mujoco.mj_forward`` before the next step.
        """
        self._load_command(cmd)
        m, d, law = self._model, self._data, self._law
        apply = law.apply_bound
        if law.state_unchanged():
            # mj_forward has just evaluated this state: mj_step = checks + mj_step1 + mj_step2,
            # and mj_step1's results are already in d
            mujoco.mj_checkPos(m, d)
            mujoco.mj_checkVel(m, d)
            apply()
            mujoco.mj_step2(m, d)
        else:
            apply()
            mujoco.mj_step(m, d)
        for _ in range(self._substeps - 1):
            apply()
            mujoco.mj_step(m, d)
        self._applied_tau = self._ctrl[self._act_span].copy()
        mujoco.mj_forward(m, d)
        w = self._warnings
        if w[_DIVERGENCE_WARNINGS[0]] or w[_DIVERGENCE_WARNINGS[1]] or w[_DIVERGENCE_WARNINGS[2]]:
            law.forget_state()
            raise SimulationDivergedError(
                f"physics diverged at t = {d.time:.4f} s (MuJoCo found a non-finite or huge "
                "position, velocity or acceleration and reset the state); call reset()"
            )
        law.remember_state()
        return self._observe()

    def _remember_evaluated(self) -> None:
        self._law.remember_state()

    def _load_command(self, cmd: MotorCommand) -> None:
        """Validate ``cmd`` (as :meth:`MotorCommand.validate`) and hand it to the motor law for
        the tick's substeps. The core takes float64 (12,) arrays in servo mode after checking
        them; anything else goes through ``cmd.validate()``, which names a bad field."""
        if not self._law.load(cmd.tau, cmd.q, cmd.dq, cmd.kp, cmd.kd, cmd.mode):
            cmd.validate()
            self._law.set(cmd.tau, cmd.q, cmd.dq, cmd.kp, cmd.kd,
                          (np.asarray(cmd.mode) == MODE_SERVO).tolist())

    def _observe(self) -> LowState:
        raw = self._raw_view if self._raw_view is not None else (
            self._data.sensordata[self._sensor_span])
        return self._sensors.observe(raw, self._applied_tau, self._data.time, self._wireless_remote)

    # ---- ground truth -------------------------------------------------------------------------
    def _foot_contacts(self) -> tuple:
        """(contact (4,) bool, force of the terrain on each foot, world frame (4, 3) N)."""
        m, d = self._model, self._data
        contact = np.zeros(NUM_LEGS, dtype=bool)
        force = np.zeros((NUM_LEGS, 3))
        if d.ncon == 0:
            return contact, force
        terrain, foot_leg = self._geom_terrain, self._foot_leg
        frames = None
        for i, (g1, g2) in enumerate(d.contact.geom.tolist()):
            leg = foot_leg.get(g2)
            foot_is_second = leg is not None and terrain[g1]
            if not foot_is_second:
                leg = foot_leg.get(g1)
                if leg is None or not terrain[g2]:
                    continue
            if frames is None:
                frames = d.contact.frame
            mujoco.mj_contactForce(m, d, i, self._force6)
            # force in the contact frame acts on geom2 along +normal; rows of frame are the axes
            f_world = frames[i].reshape(3, 3).T @ self._force6[:3]
            force[leg] += f_world if foot_is_second else -f_world
            contact[leg] = True
        return contact, force

    def foot_contact(self) -> np.ndarray:
        """Ground truth: whether each foot geom touches a terrain geom now, (4,) bool, leg order
        FR, FL, RR, RL (the ``foot_contact`` of :meth:`truth`, without the forces)."""
        return self._contacts.foot_contact(self._data.contact.geom)

    def base_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact trunk state now, without the contact and terrain parts of :meth:`truth`:
        (position m (3,), quaternion (w, x, y, z) (4,), linear velocity world frame m/s (3,),
        angular velocity body frame rad/s (3,)), the same values as the fields of
        :meth:`truth` (fresh arrays; for scoring and tests only)."""
        d, idx = self._data, self._idx
        b, v = idx.base_qpos_adr, idx.base_dof_adr
        pose = d.qpos[b:b + 7].copy()
        twist = d.qvel[v:v + 6].copy()
        return pose[:3], pose[3:], twist[:3], twist[3:]

    def truth(self) -> GroundTruth:
        """Exact state now (for scoring and tests only; never feed it to the controller)."""
        d, idx = self._data, self._idx
        base_pos, base_quat, lin_vel, ang_vel = self.base_truth()
        contact, force = self._foot_contacts()
        return GroundTruth(
            time_s=float(d.time),
            base_pos=base_pos,
            base_quat=base_quat,
            base_lin_vel_world=lin_vel,
            base_ang_vel_body=ang_vel,
            foot_pos_world=d.geom_xpos[idx.foot_geom],  # fancy indexing copies
            foot_contact=contact,
            foot_force_world=force,
            terrain_height_under_base=float(self._scene.height_at(float(base_pos[0]),
                                                                  float(base_pos[1]))),
            applied_torque=self._applied_tau.copy(),
            pseudo_contact=self._sensors.pseudo_active.copy(),
        )

    def fell(self) -> bool:
        """True if a trunk, hip or thigh geom touches the terrain, |roll| or |pitch| exceeds
        60 deg, or the trunk origin is less than 0.12 m above the terrain below it (or there is
        no terrain below it)."""
        d = self._data
        if self._contacts.contact_or_tilt_fall(d.contact.geom, self._qpos, FALL_TILT_RAD):
            return True
        b = self._idx.base_qpos_adr
        x, y, z = self._qpos[b:b + 3].tolist()
        cx, cy, ground = self._terrain_below
        if not math.hypot(x - cx, y - cy) < FALL_HEIGHT_REUSE_M:
            ground = float(self._scene.height_at(x, y))
            self._terrain_below = (x, y, ground)
        height = z - ground
        return not height >= FALL_MIN_HEIGHT_M  # a NaN height (no ground) is a fall
