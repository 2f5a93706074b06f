"""The simulator adapter: LowState out, MotorCommand in, ground truth apart, seeded sensors."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from proprio_safe.lowlevel import (
    TORQUE_LIMITS,
    LowLevelError,
    LowState,
    MotorCommand,
    motor_law,
)
from proprio_safe.sim.go1_model import build_model, go1_spec, pose_q
from proprio_safe.sim.go1sim import Go1Sim, SimulationDivergedError
from proprio_safe.sim.instrument import JOINT_NAMES_MODEL
from proprio_safe.sim.sensors import SensorConfig
from proprio_safe.sim.stand import run_stand

LOWSTATE_FIELDS = ["quaternion", "gyroscope", "accelerometer", "q", "dq", "tau_est", "foot_force",
                   "tick", "wireless_remote"]


def stand_cmd(kp: float = 70.0, kd: float = 2.5) -> MotorCommand:
    cmd = MotorCommand.zeros()
    cmd.q[:] = pose_q("stand")
    cmd.kp[:] = kp
    cmd.kd[:] = kd
    return cmd


def as_vector(state: LowState) -> np.ndarray:
    return np.concatenate([state.quaternion, state.gyroscope, state.accelerometer, state.q,
                           state.dq, state.tau_est, state.foot_force, [state.tick]])


# ---- a Go1 MJCF written differently (menagerie style), generated from the fact-sheet numbers ----
from foreign_go1 import menagerie_like_mjcf  # noqa: E402


@pytest.fixture(scope="module")
def foreign_model_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("foreign") / "go1_menagerie_like.xml"
    path.write_text(menagerie_like_mjcf())
    return path


@pytest.fixture(scope="module")
def flat_sim() -> Go1Sim:
    return Go1Sim("flat", seed=1)


# ---- standing ----------------------------------------------------------------------------------
def test_stands_ten_seconds_on_flat_ground():
    result = run_stand("flat", seconds=10.0, seed=0)
    assert not result["fell"]
    assert 0.24 < result["base_height_mean_m"] < 0.29
    assert result["base_xy_drift_m"] < 0.02
    assert result["sim_time_s"] == pytest.approx(10.0)
    assert result["max_abs_torque_nm"] < 23.7


def test_stands_ten_seconds_on_15_degree_slope_without_sliding_away():
    result = run_stand("slope15", seconds=10.0, seed=0)
    assert not result["fell"]
    assert result["base_xy_drift_m"] < 0.03
    assert result["base_height_min_m"] > 0.22


def test_stands_with_joint_pd_alone_on_flat_ground():
    result = run_stand("flat", seconds=5.0, seed=0, feedforward=False)
    assert not result["fell"]
    assert result["base_height_min_m"] > 0.22


# ---- observation contents ----------------------------------------------------------------------
def test_observation_has_exactly_the_go1_lowstate_fields(flat_sim):
    state = flat_sim.reset()
    assert type(state) is LowState
    assert [f.name for f in dataclasses.fields(state)] == LOWSTATE_FIELDS
    assert sorted(vars(state)) == sorted(LOWSTATE_FIELDS)
    state.validate()
    assert len(state.wireless_remote) == 40


def test_observation_does_not_depend_on_base_xy():
    config = SensorConfig.noiseless()
    a = Go1Sim("flat", seed=0, sensors=config)
    b = Go1Sim("flat", seed=0, sensors=config)
    a.reset()
    b.reset()
    b.data.qpos[0:2] += (0.7, -0.4)
    mujoco.mj_forward(b.model, b.data)
    cmd = stand_cmd()
    for _ in range(50):
        sa, sb = a.step(cmd), b.step(cmd)
    assert not np.allclose(a.truth().base_pos[:2], b.truth().base_pos[:2])
    np.testing.assert_allclose(as_vector(sa), as_vector(sb), atol=1e-8)


def test_joint_readings_follow_motor_order_by_joint_name():
    sim = Go1Sim("flat", sensors=SensorConfig.noiseless())
    sim.reset()
    rng = np.random.default_rng(0)
    cmd = MotorCommand.zeros()
    cmd.tau[:] = rng.uniform(-3, 3, 12)
    state = sim.step(cmd)
    for i, name in enumerate(JOINT_NAMES_MODEL):
        assert state.q[i] == pytest.approx(sim.data.joint(name).qpos[0], abs=1e-12)
        assert state.dq[i] == pytest.approx(sim.data.joint(name).qvel[0], abs=1e-12)
        assert sim.data.actuator(sim.model.actuator(i).name).ctrl[0] == pytest.approx(cmd.tau[i])


def test_imu_reads_true_orientation_and_gravity_at_rest():
    sim = Go1Sim("flat", sensors=SensorConfig.noiseless())
    sim.reset()
    cmd = stand_cmd()
    for _ in range(1000):
        state = sim.step(cmd)
    quat = sim.truth().base_quat
    np.testing.assert_allclose(state.quaternion, quat, atol=1e-12)
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    gravity_in_body = mat.reshape(3, 3).T @ np.array([0.0, 0.0, 9.81])
    np.testing.assert_allclose(state.accelerometer, gravity_in_body, atol=0.02)
    np.testing.assert_allclose(state.gyroscope, 0.0, atol=1e-3)
    assert state.tick == 2000


def test_foot_force_reads_normal_force_in_newtons_at_one_unit_per_newton():
    sim = Go1Sim("flat", sensors=SensorConfig.noiseless())
    sim.reset()
    cmd = stand_cmd()
    for _ in range(1000):
        state = sim.step(cmd)
    truth = sim.truth()
    assert truth.foot_contact.all()
    weight = float(sim.model.body_mass.sum()) * 9.81
    assert truth.foot_force_world[:, 2].sum() == pytest.approx(weight, rel=1e-3)
    np.testing.assert_allclose(state.foot_force, truth.foot_force_world[:, 2], rtol=1e-3, atol=0.2)


# ---- command validation and torque limits -------------------------------------------------------
def _snapshot(sim: Go1Sim) -> tuple:
    return sim.time, sim.data.qpos.copy(), sim.data.qvel.copy(), sim.data.ctrl.copy()


@pytest.mark.parametrize(
    "field, value, message",
    [("q", np.r_[np.zeros(11), np.nan], "MotorCommand.q"),
     ("tau", np.zeros(11), "MotorCommand.tau: got shape (11,)"),
     ("kd", np.full(12, np.inf), "MotorCommand.kd"),
     ("kp", -np.ones(12), "MotorCommand.kp")],
)
def test_bad_command_is_refused_and_state_unchanged(flat_sim, field, value, message):
    flat_sim.reset()
    flat_sim.step(stand_cmd())
    before = _snapshot(flat_sim)
    cmd = stand_cmd()
    setattr(cmd, field, value)
    with pytest.raises(LowLevelError, match=message.replace("(", r"\(").replace(")", r"\)")):
        flat_sim.step(cmd)
    after = _snapshot(flat_sim)
    assert before[0] == after[0]
    for x, y in zip(before[1:], after[1:]):
        np.testing.assert_array_equal(x, y)


def test_torques_are_clamped_to_go1_limits():
    sim = Go1Sim("flat", sensors=SensorConfig.noiseless())
    sim.reset()
    cmd = MotorCommand.zeros()
    cmd.tau[:] = np.tile([100.0, -100.0, 100.0], 4)
    state = sim.step(cmd)
    expected = np.tile([23.7, -23.7, 35.55], 4)
    np.testing.assert_allclose(sim.truth().applied_torque, expected)
    np.testing.assert_allclose(state.tau_est, expected)
    np.testing.assert_allclose(np.abs(sim.data.ctrl), TORQUE_LIMITS)


def test_damping_mode_applies_only_damping():
    sim = Go1Sim("flat", sensors=SensorConfig.noiseless())
    sim.reset()
    cmd = stand_cmd(kp=70.0, kd=2.0)
    cmd.q[:] += 0.5
    cmd.mode[:] = 0x00
    sim.step(cmd)
    dq = sim.data.qvel[sim.indices.dof_adr]
    np.testing.assert_allclose(sim.truth().applied_torque, -2.0 * dq, atol=0.5)
    assert np.all(np.abs(sim.truth().applied_torque) < 5.0)


# ---- seeding -----------------------------------------------------------------------------------
def _run(sim: Go1Sim, ticks: int = 100) -> np.ndarray:
    cmd = stand_cmd()
    return np.array([as_vector(sim.step(cmd)) for _ in range(ticks)])


def test_same_seed_gives_identical_runs_and_other_seed_differs():
    a = _run(Go1Sim("flat", seed=5))
    b = _run(Go1Sim("flat", seed=5))
    c = _run(Go1Sim("flat", seed=6))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_reset_with_seed_reseeds_the_noise():
    sim = Go1Sim("flat", seed=5)
    first = _run(sim)
    sim.reset(seed=9)
    other = _run(sim)
    sim.reset(seed=5)
    again = _run(sim)
    np.testing.assert_array_equal(first, again)
    assert not np.allclose(first, other)


# ---- pseudo-contacts ---------------------------------------------------------------------------
def test_explicit_pseudo_contact_window_reads_below_threshold_while_in_contact():
    config = SensorConfig(pseudo_contact_windows=((1, 0.5, 1.0),))
    sim = Go1Sim("flat", sensors=config, seed=2)
    sim.reset()
    cmd = stand_cmd()
    inside, outside = [], []
    for _ in range(750):
        state = sim.step(cmd)
        truth = sim.truth()
        assert truth.foot_contact[1]
        if 0.5 <= sim.time < 1.0:
            assert truth.pseudo_contact[1]
            inside.append(state.foot_force[1])
        elif sim.time > 0.2:
            outside.append(state.foot_force[1])
    assert len(inside) == 250
    assert max(inside) <= config.pseudo_contact_ceiling
    assert min(outside) > 10.0


def test_random_pseudo_contacts_open_a_window_per_stance_segment():
    config = SensorConfig(pseudo_contact_prob=1.0, pseudo_contact_delay_s=(0.1, 0.1),
                          pseudo_contact_duration_s=(0.2, 0.2))
    sim = Go1Sim("flat", sensors=config, seed=3)
    sim.reset()
    cmd = stand_cmd()
    low_in_contact = np.zeros(4, dtype=int)
    for _ in range(500):
        state = sim.step(cmd)
        truth = sim.truth()
        loaded = truth.foot_contact & (truth.foot_force_world[:, 2] > 10.0)
        low_in_contact += loaded & (state.foot_force < 5.0)
    # every foot touched down once, in the first ticks; its window covers 0.2 s = 100 ticks
    assert np.all(np.abs(low_in_contact - 100) <= 2)


def test_no_pseudo_contacts_by_default():
    sim = Go1Sim("flat", seed=4)
    sim.reset()
    cmd = stand_cmd()
    for _ in range(300):
        state = sim.step(cmd)
    assert np.all(state.foot_force > 10.0)
    assert not sim.truth().pseudo_contact.any()


# ---- reset placement and falls -----------------------------------------------------------------
def _clearances(sim: Go1Sim) -> np.ndarray:
    truth = sim.truth()
    out = []
    for p in truth.foot_pos_world:
        n = sim.scene.normal_at(p[0], p[1])
        out.append((p[2] - sim.scene.height_at(p[0], p[1])) * n[2] - 0.02)
    return np.array(out)


@pytest.mark.parametrize("scene", ["flat", "slope15"])
def test_reset_puts_feet_on_the_terrain_not_inside(scene):
    sim = Go1Sim(scene)
    sim.reset()
    clearance = _clearances(sim)
    assert clearance.min() >= -1e-9
    assert clearance.max() <= 1e-3
    truth = sim.truth()
    assert truth.base_pos[:2] == pytest.approx(sim.scene.spawn[:2])
    np.testing.assert_allclose(truth.base_lin_vel_world, 0.0)
    assert not sim.fell()


def test_reset_on_slope_aligns_trunk_with_the_terrain_normal():
    sim = Go1Sim("slope15")
    sim.reset()
    quat = sim.truth().base_quat
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, quat)
    body_z = mat.reshape(3, 3)[:, 2]
    x, y, _ = sim.scene.spawn
    np.testing.assert_allclose(body_z, sim.scene.normal_at(x, y), atol=1e-9)
    assert math.degrees(math.acos(body_z[2])) == pytest.approx(15.0, abs=0.01)


def test_lying_pose_counts_as_fallen_and_standing_does_not():
    sim = Go1Sim("flat")
    sim.reset(pose="stand")
    assert not sim.fell()
    sim.reset(pose="lying")
    assert sim.truth().base_height_above_terrain == pytest.approx(0.057, abs=1e-6)
    assert sim.fell()


def test_tilted_trunk_counts_as_fallen():
    sim = Go1Sim("flat")
    sim.reset()
    angle = math.radians(70.0)
    sim.data.qpos[3:7] = (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)
    sim.data.qpos[2] = 1.0
    mujoco.mj_forward(sim.model, sim.data)
    assert sim.fell()


def test_bad_arguments_are_refused_with_clear_messages():
    with pytest.raises(ValueError, match="control_dt / physics_dt"):
        Go1Sim("flat", control_dt=0.002, physics_dt=0.0015)
    with pytest.raises(ValueError, match="physics_dt"):
        Go1Sim("flat", physics_dt=float("nan"))
    sim = Go1Sim("flat")
    with pytest.raises(ValueError, match="pose: 'sitting'"):
        sim.reset(pose="sitting")
    with pytest.raises(ValueError, match="pseudo_contact_prob"):
        SensorConfig(pseudo_contact_prob=1.5)
    with pytest.raises(ValueError, match=r"pseudo_contact_windows\[0\]: leg 4"):
        SensorConfig(pseudo_contact_windows=((4, 0.0, 1.0),))


# ---- foreign model -----------------------------------------------------------------------------
def test_foreign_model_is_adapted_to_torque_motors_and_onboard_sensors(foreign_model_path):
    model = build_model("flat", model_path=foreign_model_path)
    assert model.nu == 12
    for i in range(12):
        assert model.actuator_biastype[i] == mujoco.mjtBias.mjBIAS_NONE  # kp 100 servo gone
        limit = TORQUE_LIMITS[i]
        np.testing.assert_allclose(model.actuator_ctrlrange[i], (-limit, limit))
    assert mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor") == -1
    assert model.nkey == 0
    assert float(model.body_mass.sum()) == pytest.approx(12.743, abs=1e-3)
    assert model.sensor("FR_foot_force").type == mujoco.mjtSensor.mjSENS_TOUCH
    assert model.site("FR_foot_site").size[0] == pytest.approx(0.028)


def test_foreign_model_stands_ten_seconds(foreign_model_path):
    result = run_stand("flat", seconds=10.0, seed=0, model_path=foreign_model_path)
    assert not result["fell"]
    assert result["base_height_min_m"] > 0.22
    assert result["base_xy_drift_m"] < 0.03


def test_foreign_model_feet_rest_on_the_terrain_at_reset(foreign_model_path):
    sim = Go1Sim("slope15", model_path=foreign_model_path)
    sim.reset()
    truth = sim.truth()
    for p in truth.foot_pos_world:
        n = sim.scene.normal_at(p[0], p[1])
        clearance = (p[2] - sim.scene.height_at(p[0], p[1])) * n[2] - 0.023
        assert -1e-9 <= clearance <= 1e-3


def test_diverged_physics_raises_instead_of_returning_reset_state(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warning to MUJOCO_LOG.TXT in the cwd
    sim = Go1Sim("flat")
    sim.reset()
    sim.data.qvel[:] = 1e300
    with pytest.raises(SimulationDivergedError, match="physics diverged"):
        sim.step(stand_cmd())
    sim.reset()
    assert not sim.fell()


def test_model_written_here_round_trips_through_the_foreign_model_path(tmp_path):
    spec = go1_spec(None)
    spec.compile()
    path = tmp_path / "go1_here.xml"
    path.write_text(spec.to_xml())
    native = build_model("flat")
    adapted = build_model("flat", model_path=path)
    assert adapted.nu == native.nu == 12
    assert adapted.nsensordata == native.nsensordata
    assert float(adapted.body_mass.sum()) == pytest.approx(float(native.body_mass.sum()))
    a = Go1Sim("flat", sensors=SensorConfig.noiseless())
    b = Go1Sim("flat", model_path=path, sensors=SensorConfig.noiseless())
    a.reset()
    b.reset()
    cmd = stand_cmd()
    for _ in range(100):
        sa, sb = a.step(cmd), b.step(cmd)
    np.testing.assert_allclose(as_vector(sa), as_vector(sb), atol=1e-6)


def test_sensor_noise_has_the_configured_spread():
    config = SensorConfig(gyro_bias_std=0.0, accel_bias_std=0.0, orientation_noise_std=0.01)
    sim = Go1Sim("flat", sensors=config, seed=11)
    sim.reset()
    cmd = stand_cmd()
    err_q, err_tau, angle = [], [], []
    for _ in range(400):
        state = sim.step(cmd)
        err_q.append(state.q - sim.data.qpos[sim.indices.qpos_adr])
        err_tau.append(state.tau_est - sim.applied_torque)
        assert np.linalg.norm(state.quaternion) == pytest.approx(1.0, abs=1e-12)
        dot = abs(float(state.quaternion @ sim.truth().base_quat))
        angle.append(2.0 * math.acos(min(1.0, dot)))
    assert np.std(err_q) == pytest.approx(config.joint_pos_noise_std, rel=0.1)
    assert np.std(err_tau) == pytest.approx(config.tau_est_noise_std, rel=0.1)
    # the rotation angle of 3-axis small-angle noise has rms sqrt(3) * std
    assert np.sqrt(np.mean(np.square(angle))) == pytest.approx(math.sqrt(3) * 0.01, rel=0.1)


# ---- the lean tick reproduces the plain formulation --------------------------------------------
def _random_command(rng: np.random.Generator) -> MotorCommand:
    cmd = MotorCommand.zeros()
    cmd.q[:] = pose_q("stand") + rng.normal(0.0, 0.3, 12)
    cmd.dq[:] = rng.normal(0.0, 2.0, 12)
    cmd.kp[:] = rng.uniform(0.0, 300.0, 12)  # large gains saturate some motors
    cmd.kd[:] = rng.uniform(0.0, 5.0, 12)
    cmd.tau[:] = rng.normal(0.0, 10.0, 12)
    cmd.mode[rng.random(12) < 0.2] = 0x00  # some motors in damping mode
    return cmd


def test_motor_law_of_a_substep_equals_lowlevel_motor_law_bit_for_bit():
    # one substep per tick: the applied torque is the law at the state before the step
    sim = Go1Sim("flat", control_dt=0.002, physics_dt=0.002)
    sim.reset()
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = sim.data.qpos[sim.indices.qpos_adr].copy()
        dq = sim.data.qvel[sim.indices.dof_adr].copy()
        cmd = _random_command(rng)
        sim.step(cmd)
        np.testing.assert_array_equal(sim.applied_torque, motor_law(cmd, q, dq))


def _plain_tick(model: mujoco.MjModel, data: mujoco.MjData, sim: Go1Sim, cmd: MotorCommand,
                substeps: int) -> None:
    idx = sim.indices
    for _ in range(substeps):
        data.ctrl[idx.actuator] = motor_law(cmd, data.qpos[idx.qpos_adr], data.qvel[idx.dof_adr])
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)


@pytest.mark.parametrize("write_state", [False, True])
def test_tick_equals_motor_law_and_mj_step_per_substep_then_mj_forward(write_state):
    # Go1Sim runs only mj_step2 for a tick's first substep after its own mj_forward, and the
    # full mj_step when the state was written in between; both give the plain result exactly.
    sim = Go1Sim("slope15", seed=2)
    sim.reset()
    rng = np.random.default_rng(4)
    for k in range(40):
        cmd = stand_cmd() if k % 2 else _random_command(rng)
        if write_state and k % 10 == 5:
            sim.data.qvel[sim.indices.dof_adr[0]] += 0.3
            sim.data.qpos[sim.indices.qpos_adr[4]] += 0.01
        plain = mujoco.MjData(sim.model)
        for name in ("qpos", "qvel", "qacc_warmstart", "ctrl"):
            getattr(plain, name)[:] = getattr(sim.data, name)
        plain.time = sim.data.time
        _plain_tick(sim.model, plain, sim, cmd, 2)
        sim.step(cmd)
        for name in ("qpos", "qvel", "sensordata"):
            np.testing.assert_array_equal(getattr(sim.data, name), getattr(plain, name), name)


def _open_loop_run(seconds: float = 1.0) -> tuple:
    """A seeded run of the adapter alone (no controller): joint PD stepping in place on the
    15 deg slope, a saturating gain burst, one leg in damping mode for 10 ticks, orientation
    noise, random and explicit pseudo-contacts; truth sampled every 5th tick."""
    sensors = SensorConfig(orientation_noise_std=0.002, pseudo_contact_prob=0.5,
                           pseudo_contact_windows=((2, 0.2, 0.3),))
    sim = Go1Sim("slope15", seed=11, sensors=sensors)
    sim.reset()
    stand = pose_q("stand")
    phase = np.repeat([0.0, math.pi, math.pi, 0.0], 3)
    states, truths, falls = [], [], 0
    for k in range(int(round(seconds / sim.control_dt))):
        t = k * sim.control_dt
        cmd = MotorCommand.zeros()
        cmd.q[:] = stand + np.tile([0.0, 0.1, -0.2], 4) * np.sin(2 * math.pi * 2.0 * t + phase)
        cmd.kp[:] = 300.0 if 0.5 <= t < 0.51 else 80.0
        cmd.kd[:] = 2.0
        cmd.tau[:] = np.tile([0.0, 0.0, -2.0], 4)
        if 0.7 <= t < 0.72:
            cmd.mode[3:6] = 0x00
        states.append(sim.step(cmd))
        if k % 5 == 0:
            truths.append(sim.truth())
        falls += sim.fell()
    return sim, states, truths, falls


def test_seeded_one_second_run_reproduces_the_trajectory_recorded_before_the_lean_tick():
    # Recorded with the plain formulation of the adapter (motor law and mj_step per substep,
    # mj_forward, allocating sensor model), before the per-tick work was made lean. On the
    # machine that recorded them the values match exactly; the tolerance only absorbs
    # floating-point differences between platforms.
    sim, states, truths, falls = _open_loop_run()
    sums = {name: float(np.sum([getattr(s, name) for s in states]))
            for name in ("quaternion", "gyroscope", "accelerometer", "q", "dq", "tau_est",
                         "foot_force")}
    recorded = {
        "quaternion": 342.91618447631635, "gyroscope": -143.23442813842675,
        "accelerometer": 6616.809678745291, "q": -2043.3469683550156,
        "dq": -215.66620257964317, "tau_est": 16214.848436523296,
        "foot_force": 39372.332769817105,
    }
    for name, value in recorded.items():
        assert sums[name] == pytest.approx(value, rel=1e-10, abs=1e-10), name
    assert falls == 0
    assert sum(int(t.foot_contact.sum()) for t in truths) == 181
    assert sum(int(t.pseudo_contact.sum()) for t in truths) == 50
    for got, want in (
        (sum(float(t.foot_force_world.sum()) for t in truths), 7970.68117418053),
        (sum(t.terrain_height_under_base for t in truths), 102.27484877041752),
        (sum(float(t.applied_torque.sum()) for t in truths), 3227.2842552956663),
        (sum(float(t.foot_pos_world.sum()) for t in truths), 432.8720658379703),
    ):
        assert got == pytest.approx(want, rel=1e-10, abs=1e-10)
    final_qpos = [
        -0.3144214552032949, 0.014853448878142321, 1.306737243791532, 0.9289799681078106,
        0.013986882394208153, -0.365100949785534, 0.05917670522260436, 0.01669961107483684,
        0.8644404243156343, -1.7554340935578792, 0.0012829787832085325, 0.9401636145483203,
        -1.887913964159207, 0.014446967062783733, 0.9508189985729354, -1.998589409486444,
        -0.04363032120950731, 0.6306122573223951, -1.7700085644222365,
    ]
    np.testing.assert_allclose(sim.data.qpos, final_qpos, rtol=1e-10, atol=1e-10)


def test_lowstates_own_their_data_across_ticks():
    # each LowState's arrays are views of one fresh buffer per tick: a kept state never changes
    sim = Go1Sim("flat", seed=1)
    first = sim.reset()
    kept = as_vector(first).copy()
    for _ in range(5):
        sim.step(stand_cmd())
    np.testing.assert_array_equal(as_vector(first), kept)


# ---- the core's kernels of the tick ----------------------------------------------------------
def test_sensor_readings_equal_the_numpy_formulation_bit_for_bit():
    from proprio_safe import _core

    rng = np.random.default_rng(5)
    std = rng.uniform(0.0, 0.5, 46)
    readings = _core.SensorReadings(std, 1.3, 0.7)
    bias = rng.normal(0.0, 0.1, 6)
    readings.set_imu_bias(bias)
    for _ in range(20):
        raw, tau = rng.normal(0.0, 10.0, 38), rng.normal(0.0, 20.0, 12)
        block = rng.standard_normal(3 * 46)
        k = 46 * int(rng.integers(0, 3))
        noise = block[k:k + 46] * std
        want = np.concatenate([raw[:4], raw[4:10] + bias, raw[10:34], tau,
                               raw[34:38] * 1.3 + 0.7])
        want[4:] += noise
        np.testing.assert_array_equal(readings.fill(raw, tau, block, k), want)


def test_motor_law_kernel_refuses_a_bad_validated_command_naming_the_field():
    from proprio_safe import _core

    law = _core.MotorLaw(list(range(12)), list(range(12)), list(range(12)), TORQUE_LIMITS)
    z = np.zeros(12)
    bad = z.copy()
    bad[4] = -1.0
    with pytest.raises(ValueError, match="MotorCommand.kd"):
        law.set(z, z, z, z, bad, [True] * 12)
    nan = z.copy()
    nan[0] = math.nan
    assert not law.load(nan, z, z, z, z, np.full(12, 0x0A, np.uint8))
    assert not law.load(z, z, z, z, z, np.zeros(12, np.uint8))  # damping: the validated path
    assert law.load(z, z, z, z, z, np.full(12, 0x0A, np.uint8))
    with pytest.raises(ValueError, match="qpos: index 5 outside the array of 5 values"):
        law.apply(np.zeros(5), np.zeros(12), np.zeros(12))


def test_contact_truth_and_fall_test_classify_the_geoms_of_each_contact():
    sim = Go1Sim("flat", seed=0)
    sim.reset(pose="lying")
    sim.step(stand_cmd(kp=0.0, kd=0.0))
    assert sim.fell()
    sim.reset()
    for _ in range(20):
        sim.step(stand_cmd())
    np.testing.assert_array_equal(sim.foot_contact(), sim.truth().foot_contact)
    assert sim.foot_contact().all() and not sim.fell()


def test_motor_law_bound_to_arrays_matches_apply_and_detects_a_written_state():
    from proprio_safe import _core

    rng = np.random.default_rng(7)
    law = _core.MotorLaw(list(range(12)), list(range(12)), list(range(12)), TORQUE_LIMITS)
    with pytest.raises(ValueError, match="no arrays bound"):
        law.apply_bound()
    qpos, qvel, ctrl = rng.normal(size=12), rng.normal(size=12), np.zeros(12)
    with pytest.raises(ValueError, match="ctrl: the same buffer as qpos"):
        law.bind(qpos, qvel, qpos)
    law.bind(qpos, qvel, ctrl)
    f = [rng.normal(size=12) for _ in range(3)] + [rng.uniform(0, 30, 12) for _ in range(2)]
    assert law.load(*f, np.full(12, 0x0A, np.uint8))
    law.apply_bound()
    want = np.zeros(12)
    law.apply(qpos, qvel, want)
    np.testing.assert_array_equal(ctrl, want)
    assert not law.state_unchanged()  # nothing remembered yet
    law.remember_state()
    assert law.state_unchanged()
    qvel[3] = np.nextafter(qvel[3], np.inf)  # a one-ulp write is a new state
    assert not law.state_unchanged()
    law.remember_state()
    law.forget_state()
    assert not law.state_unchanged()
