"""Go1 leg kinematics and mass properties of ``proprio_safe._core`` checked against MuJoCo.

The MJCF models are built here from the fact-sheet numbers (URDF geometry and link inertials), so
MuJoCo's own kinematics and Jacobians are the reference, not our formulas.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from proprio_safe import _core

LEGS = ("FR", "FL", "RR", "RL")
# Per leg: (front sign, side sign) with side +1 for left legs.
SIGNS = {"FR": (1, -1), "FL": (1, 1), "RR": (-1, -1), "RL": (-1, 1)}
HIP_X, HIP_Y, ABDUCTION, THIGH, CALF = 0.1881, 0.04675, 0.08, 0.213, 0.213
# URDF joint ranges (hip, thigh, calf), rad.
Q_MIN = np.array([-0.863, -0.686, -2.818])
Q_MAX = np.array([0.863, 4.501, -0.888])


def _vec(v: tuple[float, ...] | np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


def leg_chain_mjcf(leg: str) -> str:
    """One leg: hip joint (axis x) at the hip offset, thigh joint (axis y) at (0, +-0.08, 0),
    calf joint (axis y) at (0, 0, -0.213), foot site at (0, 0, -0.213); world = trunk frame."""
    f, s = SIGNS[leg]
    inertial = '<inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>'
    return f"""
<mujoco model="{leg}_chain">
  <worldbody>
    <body name="hip" pos="{_vec((f * HIP_X, s * HIP_Y, 0))}">
      {inertial}
      <joint name="hip" type="hinge" axis="1 0 0"/>
      <body name="thigh" pos="{_vec((0, s * ABDUCTION, 0))}">
        {inertial}
        <joint name="thigh" type="hinge" axis="0 1 0"/>
        <body name="calf" pos="0 0 {-THIGH!r}">
          {inertial}
          <joint name="calf" type="hinge" axis="0 1 0"/>
          <site name="foot" pos="0 0 {-CALF!r}"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>"""


def random_angles(rng: np.random.Generator, n: int) -> np.ndarray:
    """n joint-angle triples uniform in the URDF ranges."""
    return rng.uniform(Q_MIN, Q_MAX, size=(n, 3))


@pytest.mark.parametrize("leg_index", range(4))
def test_foot_position_and_jacobian_match_mujoco_site_and_jacsite(leg_index: int) -> None:
    leg = LEGS[leg_index]
    model = mujoco.MjModel.from_xml_string(leg_chain_mjcf(leg))
    data = mujoco.MjData(model)
    site = model.site("foot").id
    jacp = np.zeros((3, model.nv))
    rng = np.random.default_rng(1000 + leg_index)
    worst_p, worst_j = 0.0, 0.0
    for q in random_angles(rng, 500):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, None, site)
        p_err = np.abs(_core.foot_position(leg_index, q) - data.site_xpos[site]).max()
        worst_p = max(worst_p, p_err)
        worst_j = max(worst_j, np.abs(_core.foot_jacobian(leg_index, q) - jacp).max())
    assert worst_p < 1e-9, worst_p
    assert worst_j < 1e-9, worst_j


def test_home_pose_foot_is_0_2648_below_the_thigh_joint() -> None:
    for i, leg in enumerate(LEGS):
        f, s = SIGNS[leg]
        p = _core.foot_position(i, [0.0, 0.9, -1.8])
        np.testing.assert_allclose(p[:2], [f * HIP_X, s * (HIP_Y + ABDUCTION)], atol=1e-12)
        assert abs(p[2] + 0.2648) < 5e-5


def test_inverse_kinematics_inverts_foot_position_and_rejects_unreachable_targets() -> None:
    rng = np.random.default_rng(7)
    checked = 0
    for q in random_angles(rng, 400):
        # The IK branch has the foot below the hip in the leg plane (every stance/swing pose).
        if THIGH * np.cos(q[1]) + CALF * np.cos(q[1] + q[2]) < 1e-3:
            continue
        for i in range(4):
            q_ik = _core.inverse_kinematics(i, _core.foot_position(i, q))
            np.testing.assert_allclose(q_ik, q, atol=1e-9)
            checked += 1
    assert checked > 600
    with pytest.raises(ValueError, match="RL target"):
        _core.inverse_kinematics(3, [-0.1881, 0.12675, -0.6])
    with pytest.raises(ValueError, match="leg"):
        _core.foot_position(4, [0.0, 0.9, -1.8])
    with pytest.raises(ValueError, match=r"q\[1\]: value NaN"):
        _core.foot_jacobian(0, [0.0, float("nan"), -1.8])


# URDF link inertials (FL values; docs/go1_facts.md, "Masses and inertias"):
# mass, com, (ixx, iyy, izz, ixy, ixz, iyz).
TRUNK = (5.204, (0.0223, 0.002, -0.0005),
         (0.0168128557, 0.063009565, 0.0716547275, -0.0002296769, -0.0002945293, -4.18731e-05))
HIP = (0.591, (-0.005657, -0.008752, -0.000102),
       (0.000334008405, 0.000619101213, 0.00040057614, -1.0826066e-05, 1.290732e-06, 1.643194e-06))
THIGH_LINK = (0.92, (-0.003342, -0.018054, -0.033451),
              (0.004431760472, 0.004485671726, 0.000740309489, 5.7496807e-05, -0.000218457134,
               0.000572001265))
CALF_LINK = (0.135862, (0.006197, 0.001408, -0.116695),
             (0.001088793059, 0.001100428748, 2.4787446e-05, -2.55679e-07, 7.117814e-06,
              2.077264e-06))
FOOT = (0.06, (0, 0, 0), (9.6e-06, 9.6e-06, 9.6e-06, 0, 0, 0))
HIP_ROTOR = (0.089, (0, 0, 0), (0.000111842, 5.9647e-05, 5.9647e-05, 0, 0, 0))
KNEE_ROTOR = (0.089, (0, 0, 0), (5.9647e-05, 0.000111842, 5.9647e-05, 0, 0, 0))


def _inertial(mass: float, com: tuple[float, ...], i6: tuple[float, ...]) -> str:
    # MJCF fullinertia order is (ixx, iyy, izz, ixy, ixz, iyz), as stored above.
    return f'<inertial pos="{_vec(com)}" mass="{mass!r}" fullinertia="{_vec(i6)}"/>'


def _mirrored(link: tuple, front: int, side: int, is_hip: bool) -> tuple:
    """Fact-sheet mirroring: right legs negate hip/thigh CoM y; hind legs negate hip CoM x;
    hip ixy * side * front, ixz * front, iyz * side; thigh ixy, iyz * side."""
    mass, (cx, cy, cz), (xx, yy, zz, xy, xz, yz) = link
    if is_hip:
        return mass, (cx * front, cy * side, cz), (xx, yy, zz, xy * side * front, xz * front,
                                                   yz * side)
    return mass, (cx, cy * side, cz), (xx, yy, zz, xy * side, xz, yz * side)


def full_robot_mjcf() -> str:
    """Whole Go1 from URDF link data; the trunk is welded to the world at the origin."""
    legs = []
    for leg in LEGS:
        f, s = SIGNS[leg]
        legs.append(f"""
    <body name="{leg}_hip_rotor" pos="{_vec((f * 0.11215, s * 0.04675, 0))}">
      {_inertial(*HIP_ROTOR)}
    </body>
    <body name="{leg}_hip" pos="{_vec((f * HIP_X, s * HIP_Y, 0))}">
      {_inertial(*_mirrored(HIP, f, s, True))}
      <joint name="{leg}_hip" axis="1 0 0"/>
      <body name="{leg}_thigh_rotor" pos="{_vec((0, s * -0.00015, 0))}">
        {_inertial(*KNEE_ROTOR)}
      </body>
      <body name="{leg}_thigh" pos="{_vec((0, s * ABDUCTION, 0))}">
        {_inertial(*_mirrored(THIGH_LINK, f, s, False))}
        <joint name="{leg}_thigh" axis="0 1 0"/>
        <body name="{leg}_calf_rotor" pos="{_vec((0, s * -0.03235, 0))}">
          {_inertial(*KNEE_ROTOR)}
        </body>
        <body name="{leg}_calf" pos="0 0 {-THIGH!r}">
          {_inertial(*CALF_LINK)}
          <joint name="{leg}_calf" axis="0 1 0"/>
          <body name="{leg}_foot" pos="0 0 {-CALF!r}">
            {_inertial(*FOOT)}
          </body>
        </body>
      </body>
    </body>""")
    return f"""
<mujoco model="go1_urdf_inertials">
  <worldbody>
    <body name="trunk">
      {_inertial(*TRUNK)}
      <body name="imu_link" pos="-0.01592 -0.06659 -0.00617">
        <inertial pos="0 0 0" mass="0.001" diaginertia="0 0 0"/>
      </body>
      {"".join(legs)}
    </body>
  </worldbody>
</mujoco>"""


def mujoco_composite(model: mujoco.MjModel, data: mujoco.MjData) -> tuple:
    """Mass, CoM and inertia about the CoM (world = trunk frame) summed from MuJoCo bodies."""
    mass = model.body_mass[1:]
    pos = data.xipos[1:]
    total = mass.sum()
    com = (mass[:, None] * pos).sum(axis=0) / total
    inertia = np.zeros((3, 3))
    for b in range(1, model.nbody):
        rot = data.ximat[b].reshape(3, 3)
        d = data.xipos[b] - com
        inertia += rot @ np.diag(model.body_inertia[b]) @ rot.T
        inertia += model.body_mass[b] * (d @ d * np.eye(3) - np.outer(d, d))
    return total, com, inertia


def test_composite_inertia_matches_mujoco_urdf_model_and_weighs_13_100_kg() -> None:
    model = mujoco.MjModel.from_xml_string(full_robot_mjcf())
    data = mujoco.MjData(model)
    assert model.nq == 12
    rng = np.random.default_rng(5)
    configurations = [np.tile([0.0, 0.9, -1.8], 4)] + list(rng.uniform(
        np.tile(Q_MIN, 4), np.tile(Q_MAX, 4), size=(50, 12)))
    for q in configurations:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        m_ref, com_ref, inertia_ref = mujoco_composite(model, data)
        mass, com, inertia = _core.composite_inertia(q)
        assert abs(mass - m_ref) < 1e-12
        np.testing.assert_allclose(com, com_ref, atol=1e-12)
        np.testing.assert_allclose(inertia, inertia_ref, atol=1e-10)
    mass, com, inertia = _core.composite_inertia(np.tile([0.0, 0.9, -1.8], 4))
    assert round(mass, 3) == 13.100
    assert inertia.shape == (3, 3) and com.shape == (3,)
