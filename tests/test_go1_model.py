"""The Go1 MuJoCo model against the fact-sheet numbers (URDF masses, kinematics, limits)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from proprio_safe.lowlevel import LEG_NAMES, MOTOR_NAMES
from proprio_safe.sim.go1_model import (
    TOTAL_MASS_URDF,
    build_model,
    go1_spec,
    leg_inertials,
    lying_leg_q,
    pose_q,
)
from proprio_safe.sim.instrument import JOINT_NAMES_MODEL

# ---- fact-sheet numbers, written out again here so the test is independent of the model code ----
HIP_XY = {"FR": (0.1881, -0.04675), "FL": (0.1881, 0.04675),
          "RR": (-0.1881, -0.04675), "RL": (-0.1881, 0.04675)}
ABDUCTION = {"FR": -0.08, "FL": 0.08, "RR": -0.08, "RL": 0.08}
L_THIGH = L_CALF = 0.213
FOOT_R = 0.02
URDF_RANGES = {"hip": (-0.863, 0.863), "thigh": (-0.686, 4.501), "calf": (-2.818, -0.888)}
URDF_EFFORT = {"hip": 23.7, "thigh": 23.7, "calf": 35.55}
SDK_LIMITS = {"hip": (-1.047, 1.047), "thigh": (-0.663, 2.966), "calf": (-2.721, -0.837)}


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def fk_foot(leg: str, q: np.ndarray) -> np.ndarray:
    """Foot centre in the trunk frame: hip offset, abduction link, thigh and calf chain."""
    r_hip = rot_x(q[0])
    r_thigh = r_hip @ rot_y(q[1])
    r_calf = r_thigh @ rot_y(q[2])
    hip = np.array([*HIP_XY[leg], 0.0])
    return (hip + r_hip @ np.array([0.0, ABDUCTION[leg], 0.0])
            + r_thigh @ np.array([0.0, 0.0, -L_THIGH]) + r_calf @ np.array([0.0, 0.0, -L_CALF]))


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model(None)


@pytest.fixture(scope="module")
def flat_model() -> mujoco.MjModel:
    return build_model("flat")


def test_total_mass_within_one_percent_of_urdf(model):
    total = float(model.body_mass.sum())
    assert TOTAL_MASS_URDF == 13.100
    assert abs(total - 13.100) / 13.100 < 0.01
    # rotors, feet and imu_link are all folded in: the sum of the URDF parts is 13.100448 kg
    assert total == pytest.approx(5.204 + 0.001 + 4 * (0.591 + 0.92 + 0.135862 + 0.06 + 3 * 0.089),
                                  abs=1e-9)


def test_composed_leg_inertias_match_menagerie_composites():
    # menagerie's leg bodies = URDF link + rotor/foot by the parallel-axis theorem
    # (docs/go1_facts.md, "Masses and inertias")
    parts = leg_inertials()
    expected = {
        "FL_hip": (0.00039938, 0.000733419, 0.000468422, -1.45897e-05, 1.24609e-06, 1.57518e-06),
        "FL_thigh": (0.0045988, 0.00468922, 0.000817448, 6.13737e-05, -0.00022753, 0.000610808),
        "FL_calf": (0.00148449, 0.00149764, 3.60682e-05, -6.18625e-07, -1.772e-05, -3.56628e-06),
    }
    for name, inertia in expected.items():
        np.testing.assert_allclose(parts[name].full_inertia(), inertia, rtol=2e-3, atol=2e-9)
    # composite masses and CoMs of menagerie, with the leg mirroring rules (same section)
    assert parts["FL_hip"].mass == pytest.approx(0.68)
    np.testing.assert_allclose(parts["FR_hip"].com[:2], (-0.0049166, 0.00762615), atol=1e-7)
    np.testing.assert_allclose(parts["RL_hip"].com[:2], (0.0049166, -0.00762615), atol=1e-7)
    assert parts["FR_thigh"].com[1] == pytest.approx(0.019315, abs=1e-6)
    assert parts["FL_thigh"].com[1] == pytest.approx(-0.019315, abs=1e-6)
    np.testing.assert_allclose(parts["RR_calf"].com, (0.00429862, 0.000976676, -0.146197),
                               atol=1e-7)


def test_model_names_follow_go1_conventions(model):
    for leg in LEG_NAMES:
        for part in ("hip", "thigh", "calf"):
            assert model.body(f"{leg}_{part}").id > 0
        assert model.geom(f"{leg}_foot").type == mujoco.mjtGeom.mjGEOM_SPHERE
        assert model.site(f"{leg}_foot_site").bodyid == model.body(f"{leg}_calf").id
    assert [model.actuator(i).name for i in range(model.nu)] == list(MOTOR_NAMES)
    imu = model.site("imu")
    assert imu.bodyid == model.body("trunk").id
    np.testing.assert_allclose(imu.pos, 0.0)


def test_joint_axes_ranges_and_dynamics_are_urdf(model):
    for name in JOINT_NAMES_MODEL:
        joint = model.joint(name)
        part = name.split("_")[1]
        np.testing.assert_allclose(joint.range, URDF_RANGES[part])
        np.testing.assert_allclose(joint.axis, (1, 0, 0) if part == "hip" else (0, 1, 0))
        assert model.jnt_limited[joint.id]
        assert model.dof_armature[joint.dofadr[0]] == pytest.approx(0.01)


def test_motors_are_torque_motors_with_urdf_effort_limits(model):
    for name in MOTOR_NAMES:
        act = model.actuator(name)
        limit = URDF_EFFORT[name.split("_")[1]]
        np.testing.assert_allclose(act.ctrlrange, (-limit, limit))
        assert model.actuator_ctrllimited[act.id]
        np.testing.assert_allclose(act.gear[:1], 1.0)
        assert act.biastype[0] == mujoco.mjtBias.mjBIAS_NONE
        assert act.gainprm[0] == 1.0
        joint_name = model.joint(act.trnid[0]).name
        assert joint_name == f"{name}_joint"


def test_options_and_foot_contact_parameters(model):
    assert model.opt.timestep == 0.001
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == 100.0
    for leg in LEG_NAMES:
        foot = model.geom(f"{leg}_foot")
        assert foot.size[0] == FOOT_R
        assert foot.condim[0] == 3
        assert foot.priority[0] == 1
        np.testing.assert_allclose(foot.friction, (0.8, 0.02, 0.01))
        np.testing.assert_allclose(foot.solimp[:3], (0.9, 0.95, 0.001))


def test_onboard_sensors_present(model):
    kinds = {model.sensor(i).name: model.sensor_type[i] for i in range(model.nsensor)}
    assert kinds["imu_quat"] == mujoco.mjtSensor.mjSENS_FRAMEQUAT
    assert kinds["imu_gyro"] == mujoco.mjtSensor.mjSENS_GYRO
    assert kinds["imu_acc"] == mujoco.mjtSensor.mjSENS_ACCELEROMETER
    for name in JOINT_NAMES_MODEL:
        assert kinds[f"{name}_pos"] == mujoco.mjtSensor.mjSENS_JOINTPOS
        assert kinds[f"{name}_vel"] == mujoco.mjtSensor.mjSENS_JOINTVEL
    for leg in LEG_NAMES:
        assert kinds[f"{leg}_foot_force"] == mujoco.mjtSensor.mjSENS_TOUCH


def _trunk_frame_feet(model: mujoco.MjModel, q12: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(model)
    data.qpos[:7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)  # trunk frame = world frame
    for name, value in zip(JOINT_NAMES_MODEL, q12):
        data.qpos[model.joint(name).qposadr[0]] = value
    mujoco.mj_kinematics(model, data)
    return np.array([data.site(f"{leg}_foot_site").xpos for leg in LEG_NAMES])


def test_feet_at_stand_keyframe_match_independent_kinematics(model):
    key = model.key("stand")
    q12 = key.qpos[7:]
    np.testing.assert_allclose(q12, np.tile([0.0, 0.9, -1.8], 4))
    feet = _trunk_frame_feet(model, q12)
    for i, leg in enumerate(LEG_NAMES):
        np.testing.assert_allclose(feet[i], fk_foot(leg, q12[3 * i:3 * i + 3]), atol=1e-3)
    # at (0, 0.9, -1.8) the foot centre is 0.2648 below the thigh joint
    # (docs/go1_facts.md, "Home pose")
    assert feet[0, 2] == pytest.approx(-0.2648, abs=1e-4)


def test_feet_at_random_poses_match_independent_kinematics(model):
    rng = np.random.default_rng(3)
    lo = np.tile([r[0] for r in URDF_RANGES.values()], 4)
    hi = np.tile([r[1] for r in URDF_RANGES.values()], 4)
    for _ in range(5):
        q12 = rng.uniform(lo, hi)
        feet = _trunk_frame_feet(model, q12)
        for i, leg in enumerate(LEG_NAMES):
            np.testing.assert_allclose(feet[i], fk_foot(leg, q12[3 * i:3 * i + 3]), atol=1e-9)


def test_foot_spheres_rest_on_the_ground_at_stand_keyframe(flat_model):
    data = mujoco.MjData(flat_model)
    mujoco.mj_resetDataKeyframe(flat_model, data, flat_model.key("stand").id)
    mujoco.mj_forward(flat_model, data)
    bottoms = [data.geom(f"{leg}_foot").xpos[2] - FOOT_R for leg in LEG_NAMES]
    assert min(bottoms) >= 0.0
    assert max(bottoms) <= 1e-3
    assert all(data.contact.dist[i] >= -1e-9 for i in range(data.ncon))


def test_lying_keyframe_rests_belly_and_feet_on_the_ground(flat_model):
    data = mujoco.MjData(flat_model)
    mujoco.mj_resetDataKeyframe(flat_model, data, flat_model.key("lying").id)
    mujoco.mj_forward(flat_model, data)
    bottoms = [data.geom(f"{leg}_foot").xpos[2] - FOOT_R for leg in LEG_NAMES]
    np.testing.assert_allclose(bottoms, 0.0, atol=1e-9)
    trunk = data.geom("trunk_geom")
    assert trunk.xpos[2] - flat_model.geom("trunk_geom").size[2] == pytest.approx(0.0, abs=1e-9)
    # the lying pose stays inside the SDK's joint limits (safety.h), so the robot can be put there
    for part, value in zip(("hip", "thigh", "calf"), lying_leg_q()):
        assert SDK_LIMITS[part][0] <= value <= SDK_LIMITS[part][1]
    np.testing.assert_allclose(pose_q("lying"), np.tile(lying_leg_q(), 4))


def test_spec_can_be_written_as_mjcf_and_reloaded(tmp_path):
    spec = go1_spec(None)
    spec.compile()
    path = tmp_path / "go1.xml"
    path.write_text(spec.to_xml())
    reloaded = mujoco.MjModel.from_xml_path(str(path))
    assert reloaded.nu == 12
    assert float(reloaded.body_mass.sum()) == pytest.approx(13.100448, abs=1e-6)
