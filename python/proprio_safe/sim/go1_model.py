"""The Go1 MuJoCo model, written in code from the Go1 URDF numbers (docs/go1_facts.md).

Bodies, masses, centres of mass and inertias follow the ``unitree_ros`` Go1 URDF. The URDF's fixed
links (rotors, feet, imu_link) are folded into their parent bodies by parallel-axis composition
(:func:`compose_inertials`), so that the model's total mass equals the URDF total (13.100 kg):

- trunk   = URDF trunk + the 4 hip rotors + imu_link (point mass),
- X_hip   = URDF hip + thigh rotor,
- X_thigh = URDF thigh + calf rotor,
- X_calf  = URDF calf + foot.

Frames: trunk x forward, y left, z up; every joint origin has zero rotation; all joint angles are 0
with the leg straight down. Units SI.

Choices that are not in the URDF (documented here because the URDF has none, or zero):

- armature 0.01 kg m^2 per joint (the reflected rotor inertia used by menagerie and the old
  unitree_mujoco model);
- joint damping 0.1 N m s/rad: a little viscous loss in the gearbox. Menagerie uses 1-2 to steady
  its stiff position servos without a velocity gain; here the controller's own Kd does that, so
  only a modest physical damping is kept;
- joint frictionloss 0.2 N m: the Coulomb friction of the URDF before 2024 and of menagerie;
- robot geoms collide with the terrain only (contype 1, conaffinity 0): no self-collision, which
  the Go1's leg layout (legs outboard of the trunk) makes rare in walking;
- foot sphere r 0.02 (URDF collision), condim 3 (sliding friction 0.8) and priority 1, so
  foot-terrain contacts use the foot's parameters whatever the terrain says, with MuJoCo's default
  solimp (0.9, 0.95, 0.001): under the standing load (about 32 N per foot) the foot sinks under
  1 mm and a robot standing on a 15 deg slope creeps a few mm in 10 s. Menagerie's softer rubber
  feet, solimp (0.015, 1, 0.031), let the foot centre sink to about 1.5 mm above the terrain
  (18.5 mm of its 20 mm radius) and creep about 1 mm/s on that slope.

Poses: ``stand`` is menagerie's home pose (0, 0.9, -1.8) per leg; ``lying`` folds the knee to
-2.7 rad and raises the thigh until the feet and the trunk box's bottom rest on the ground together.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Dict, Iterable, Optional, Sequence, Tuple, Union

import mujoco
import numpy as np

from ..lowlevel import LEG_NAMES, TORQUE_LIMITS
from .instrument import instrument_go1_spec, load_foreign_go1_spec
from .scene import Scene, load_scene

#: Numbers given as a sequence or a 1-d array.
FloatSeq = Union[Sequence[float], np.ndarray]

# ---- kinematics (docs/go1_facts.md, "Kinematics") ----------------------------------------------
#: Hip (abduction) joint position in the trunk frame, FR, FL, RR, RL (m).
HIP_OFFSETS = np.array([[0.1881, -0.04675, 0.0], [0.1881, 0.04675, 0.0],
                        [-0.1881, -0.04675, 0.0], [-0.1881, 0.04675, 0.0]])
ABDUCTION_LINK_LENGTH = 0.08  #: thigh joint in the hip frame is (0, +-0.08, 0), + for left legs (m)
THIGH_LENGTH = 0.213  #: calf joint in the thigh frame is (0, 0, -0.213) (m)
CALF_LENGTH = 0.213  #: foot centre in the calf frame is (0, 0, -0.213) (m)
FOOT_RADIUS = 0.02  #: URDF collision sphere (m)

#: +1 for left legs, -1 for right legs (the URDF's "mirror").
LEG_SIDE = np.array([-1.0, 1.0, -1.0, 1.0])
#: +1 for front legs, -1 for hind legs (the URDF's "front_hind").
LEG_FRONT = np.array([1.0, 1.0, -1.0, -1.0])

# ---- joint limits, order hip, thigh, calf ------------------------------------------------------
# (docs/go1_facts.md, "Joint limits, torques and velocities")
JOINT_RANGES = np.array([[-0.863, 0.863], [-0.686, 4.501], [-2.818, -0.888]])  #: URDF (rad)
JOINT_TORQUE_LIMITS = TORQUE_LIMITS[:3].copy()  #: URDF effort (N m): 23.7, 23.7, 35.55
JOINT_ARMATURE = 0.01  #: kg m^2
JOINT_DAMPING = 0.1  #: N m s/rad
JOINT_FRICTIONLOSS = 0.2  #: N m

# ---- contact and options (docs/go1_facts.md, "MuJoCo model: contact and collision") ------------
FOOT_FRICTION = (0.8, 0.02, 0.01)
# MuJoCo's default impedance: the foot sinks < 1 mm under the standing load. The softer
# menagerie setting (0.015, 1, 0.031) lets it sink 18.5 mm of its 20 mm radius, which would bias
# every foot-height measurement the estimator scores against.
FOOT_SOLIMP = (0.9, 0.95, 0.001)
# Sliding friction only. Menagerie's condim 6 adds rolling friction 0.01 m (a 1 cm rolling lever
# on a 2 cm rubber ball, some 30x a rubber-on-floor rolling resistance): it resists the calf
# rotating over the foot and absorbed ~5 N of every walking stride's propulsion in our runs.
FOOT_CONDIM = 3
FOOT_PRIORITY = 1
TIMESTEP = 0.001  #: physics step (s); the adapter takes 2 per 500 Hz control tick
IMPRATIO = 100.0

# ---- collision primitives (docs/go1_facts.md, "MuJoCo model: contact and collision") -----------
TRUNK_HALF_SIZE = (0.1881, 0.04675, 0.057)  #: URDF trunk box 0.3762 x 0.0935 x 0.114, halved (m)
HIP_CYLINDER = (0.046, 0.02)  #: radius, half-length along y, at (0, +-0.08, 0) in the hip frame (m)
THIGH_CAPSULE_RADIUS = 0.017  #: half of the URDF thigh box thickness 0.034 (m)
CALF_CAPSULE_RADIUS = 0.008  #: half of the URDF calf box width 0.016 (m)

# ---- masses, FL values in link axes (docs/go1_facts.md, "Masses and inertias") -----------------
TRUNK_MASS, TRUNK_COM = 5.204, (0.0223, 0.002, -0.0005)
TRUNK_INERTIA = (0.0168128557, 0.063009565, 0.0716547275, -0.0002296769, -0.0002945293,
                 -4.18731e-05)
HIP_MASS, HIP_COM = 0.591, (-0.005657, -0.008752, -0.000102)
HIP_INERTIA = (0.000334008405, 0.000619101213, 0.00040057614, -1.0826066e-05, 1.290732e-06,
               1.643194e-06)
THIGH_MASS, THIGH_COM = 0.92, (-0.003342, -0.018054, -0.033451)
THIGH_INERTIA = (0.004431760472, 0.004485671726, 0.000740309489, 5.7496807e-05, -0.000218457134,
                 0.000572001265)
CALF_MASS, CALF_COM = 0.135862, (0.006197, 0.001408, -0.116695)
CALF_INERTIA = (0.001088793059, 0.001100428748, 2.4787446e-05, -2.55679e-07, 7.117814e-06,
                2.077264e-06)
ROTOR_MASS = 0.089
HIP_ROTOR_INERTIA = (0.000111842, 5.9647e-05, 5.9647e-05, 0.0, 0.0, 0.0)
LEG_ROTOR_INERTIA = (5.9647e-05, 0.000111842, 5.9647e-05, 0.0, 0.0, 0.0)  #: thigh and calf rotors
HIP_ROTOR_POS = (0.11215, 0.04675, 0.0)  #: in the trunk, signs as the hip offset (FL values)
THIGH_ROTOR_POS = (0.0, -0.00015, 0.0)  #: in the hip frame (FL; y mirrored for right legs)
CALF_ROTOR_POS = (0.0, -0.03235, 0.0)  #: in the thigh frame (FL; y mirrored for right legs)
FOOT_MASS = 0.06
FOOT_INERTIA = (9.6e-06, 9.6e-06, 9.6e-06, 0.0, 0.0, 0.0)
IMU_MASS, IMU_POS = 0.001, (-0.01592, -0.06659, -0.00617)

#: URDF total mass (kg): trunk + imu + 4 x (hip, thigh, calf, foot, 3 rotors).
TOTAL_MASS_URDF = 13.100

# ---- poses ---------------------------------------------------------------------------------------
#: Standing joint angles per leg (hip, thigh, calf), rad: menagerie's home pose.
STAND_LEG_Q = (0.0, 0.9, -1.8)
#: Knee angle of the lying pose (inside the SDK's -2.721 limit), rad.
LYING_CALF_Q = -2.7


def _inertia_matrix(i6: FloatSeq) -> np.ndarray:
    ixx, iyy, izz, ixy, ixz, iyz = i6
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


@dataclass(frozen=True)
class Inertial:
    """A rigid mass: ``mass`` (kg), ``com`` (3,) in the link frame (m), ``inertia`` (3, 3) about
    the CoM in link axes (kg m^2)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray

    @classmethod
    def of(cls, mass: float, com: FloatSeq, i6: FloatSeq) -> Inertial:
        """From URDF-style numbers: mass, CoM and (ixx, iyy, izz, ixy, ixz, iyz)."""
        return cls(float(mass), np.asarray(com, dtype=float), _inertia_matrix(i6))

    def full_inertia(self) -> Tuple[float, ...]:
        """(ixx, iyy, izz, ixy, ixz, iyz), MuJoCo's ``fullinertia`` order."""
        i = self.inertia
        return (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])


def compose_inertials(parts: Iterable[Inertial]) -> Inertial:
    """Combine rigid masses expressed in one frame (parallel-axis theorem)."""
    parts = list(parts)
    mass = sum(p.mass for p in parts)
    com = np.asarray(sum(p.mass * p.com for p in parts) / mass)
    inertia = np.zeros((3, 3))
    for p in parts:
        r = p.com - com
        inertia += p.inertia + p.mass * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return Inertial(mass, com, inertia)


def _signed(values: Sequence[float], signs: Sequence[float]) -> np.ndarray:
    return np.asarray(values, dtype=float) * np.asarray(signs, dtype=float)


def trunk_inertial() -> Inertial:
    """URDF trunk + 4 hip rotors + imu_link, in the trunk frame."""
    parts = [Inertial.of(TRUNK_MASS, TRUNK_COM, TRUNK_INERTIA),
             Inertial.of(IMU_MASS, IMU_POS, (0.0,) * 6)]
    for leg in range(4):
        pos = _signed(HIP_ROTOR_POS, (LEG_FRONT[leg], LEG_SIDE[leg], 1.0))
        parts.append(Inertial.of(ROTOR_MASS, pos, HIP_ROTOR_INERTIA))
    return compose_inertials(parts)


def hip_inertial(leg: int) -> Inertial:
    """URDF hip link + thigh rotor of ``leg`` (0..3, FR FL RR RL), in the hip frame.

    Mirroring (leg.xacro): CoM y x side, CoM x x front; ixy x side x front, ixz x front, iyz x side.
    """
    side, front = LEG_SIDE[leg], LEG_FRONT[leg]
    hip = Inertial.of(HIP_MASS, _signed(HIP_COM, (front, side, 1.0)),
                      _signed(HIP_INERTIA, (1, 1, 1, side * front, front, side)))
    rotor = Inertial.of(ROTOR_MASS, _signed(THIGH_ROTOR_POS, (1, side, 1)), LEG_ROTOR_INERTIA)
    return compose_inertials([hip, rotor])


def thigh_inertial(leg: int) -> Inertial:
    """URDF thigh link + calf rotor, in the thigh frame (CoM y, ixy, iyz mirrored for right
    legs)."""
    side = LEG_SIDE[leg]
    thigh = Inertial.of(THIGH_MASS, _signed(THIGH_COM, (1, side, 1)),
                        _signed(THIGH_INERTIA, (1, 1, 1, side, 1, side)))
    rotor = Inertial.of(ROTOR_MASS, _signed(CALF_ROTOR_POS, (1, side, 1)), LEG_ROTOR_INERTIA)
    return compose_inertials([thigh, rotor])


def calf_inertial() -> Inertial:
    """URDF calf link + foot (the same for every leg), in the calf frame."""
    return compose_inertials([Inertial.of(CALF_MASS, CALF_COM, CALF_INERTIA),
                              Inertial.of(FOOT_MASS, (0.0, 0.0, -CALF_LENGTH), FOOT_INERTIA)])


def leg_q(hip: float, thigh: float, calf: float) -> np.ndarray:
    """The 12 joint angles (FR, FL, RR, RL x hip, thigh, calf) with every leg at one pose (rad)."""
    return np.tile(np.array([hip, thigh, calf], dtype=float), 4)


def lying_leg_q() -> Tuple[float, float, float]:
    """Lying pose per leg: knee at :data:`LYING_CALF_Q` and the thigh angle at which the foot
    sphere's bottom is level with the trunk box's bottom, so belly and feet both rest on flat
    ground.

    With thigh angle a and knee angle b the foot centre lies
    ``THIGH_LENGTH*cos(a) + CALF_LENGTH*cos(a + b)`` below the thigh joint (equal lengths:
    ``2 l cos(b/2) cos(a + b/2)``), which must equal ``TRUNK_HALF_SIZE[2] - FOOT_RADIUS``.
    """
    b = LYING_CALF_Q
    drop = (TRUNK_HALF_SIZE[2] - FOOT_RADIUS) / THIGH_LENGTH
    a = math.acos(drop / (2.0 * math.cos(b / 2.0))) - b / 2.0
    return (0.0, a, b)


def pose_q(pose: str) -> np.ndarray:
    """Joint angles (12,) of a named pose, ``"stand"`` or ``"lying"`` (rad)."""
    if pose == "stand":
        return leg_q(*STAND_LEG_Q)
    if pose == "lying":
        return leg_q(*lying_leg_q())
    raise ValueError(f"pose: {pose!r} is not a known pose (expected 'stand' or 'lying')")


#: Names of the poses :func:`pose_q` knows.
POSES = ("stand", "lying")


def foot_in_trunk(leg: int, q_leg: FloatSeq) -> np.ndarray:
    """Foot centre of ``leg`` in the trunk frame for joint angles (hip, thigh, calf) (m)."""
    q1, q2, q3 = q_leg
    x = -THIGH_LENGTH * math.sin(q2) - CALF_LENGTH * math.sin(q2 + q3)
    z_leg = -THIGH_LENGTH * math.cos(q2) - CALF_LENGTH * math.cos(q2 + q3)
    y_leg = LEG_SIDE[leg] * ABDUCTION_LINK_LENGTH
    # abduction about +x
    y = y_leg * math.cos(q1) - z_leg * math.sin(q1)
    z = y_leg * math.sin(q1) + z_leg * math.cos(q1)
    return HIP_OFFSETS[leg] + np.array([x, y, z])


def rest_height(pose: str) -> float:
    """Trunk origin height (m) at which ``pose`` rests on flat ground at z = 0 with a level trunk:
    the deepest of the foot-sphere bottoms and the trunk-box bottom touches z = 0."""
    q = pose_q(pose)
    feet = max(-foot_in_trunk(leg, q[3 * leg:3 * leg + 3])[2] + FOOT_RADIUS for leg in range(4))
    return max(feet, TRUNK_HALF_SIZE[2])


# ---- spec construction ---------------------------------------------------------------------------
_QUAT_Z_TO_Y = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)  # rotates a cylinder's axis from z to y
_ROBOT_RGBA = (0.25, 0.25, 0.28, 1.0)
_FOOT_RGBA = (0.1, 0.1, 0.1, 1.0)


def _set_inertial(body: mujoco.MjsBody, inertial: Inertial) -> None:
    body.mass = inertial.mass
    body.ipos = inertial.com
    body.fullinertia = inertial.full_inertia()
    body.explicitinertial = True


def _collision_geom(body: mujoco.MjsBody, **kwargs: object) -> mujoco.MjsGeom:
    geom = body.add_geom(**kwargs)
    geom.contype = 1
    geom.conaffinity = 0
    geom.rgba = kwargs.get("rgba", _ROBOT_RGBA)
    return geom


def _add_joint(body: mujoco.MjsBody, name: str, axis: Sequence[float], j: int) -> None:
    joint = body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=axis)
    joint.range = JOINT_RANGES[j]
    joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    joint.armature = JOINT_ARMATURE
    joint.damping = (JOINT_DAMPING, 0.0, 0.0)  # linear term only
    joint.frictionloss = JOINT_FRICTIONLOSS
    joint.actfrcrange = (-JOINT_TORQUE_LIMITS[j], JOINT_TORQUE_LIMITS[j])
    joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_TRUE


def _add_leg(trunk: mujoco.MjsBody, leg: int) -> None:
    name = LEG_NAMES[leg]
    side = LEG_SIDE[leg]
    hip = trunk.add_body(name=f"{name}_hip", pos=HIP_OFFSETS[leg])
    _set_inertial(hip, hip_inertial(leg))
    _add_joint(hip, f"{name}_hip_joint", (1.0, 0.0, 0.0), 0)
    _collision_geom(hip, name=f"{name}_hip_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=(HIP_CYLINDER[0], HIP_CYLINDER[1], 0.0),
                    pos=(0.0, side * ABDUCTION_LINK_LENGTH, 0.0), quat=_QUAT_Z_TO_Y)

    thigh = hip.add_body(name=f"{name}_thigh", pos=(0.0, side * ABDUCTION_LINK_LENGTH, 0.0))
    _set_inertial(thigh, thigh_inertial(leg))
    _add_joint(thigh, f"{name}_thigh_joint", (0.0, 1.0, 0.0), 1)
    r = THIGH_CAPSULE_RADIUS
    _collision_geom(thigh, name=f"{name}_thigh_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    size=(r, 0.0, 0.0), fromto=(0.0, 0.0, -r, 0.0, 0.0, -THIGH_LENGTH + r))

    calf = thigh.add_body(name=f"{name}_calf", pos=(0.0, 0.0, -THIGH_LENGTH))
    _set_inertial(calf, calf_inertial())
    _add_joint(calf, f"{name}_calf_joint", (0.0, 1.0, 0.0), 2)
    rc = CALF_CAPSULE_RADIUS
    # ends 1.5 foot radii above the foot centre, so the foot sphere is always the lowest point
    _collision_geom(calf, name=f"{name}_calf_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    size=(rc, 0.0, 0.0),
                    fromto=(0.0, 0.0, 0.0, 0.0, 0.0, -CALF_LENGTH + 1.5 * FOOT_RADIUS))
    foot = _collision_geom(calf, name=f"{name}_foot", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                           size=(FOOT_RADIUS, 0.0, 0.0), pos=(0.0, 0.0, -CALF_LENGTH),
                           rgba=_FOOT_RGBA)
    foot.condim = FOOT_CONDIM
    foot.friction = FOOT_FRICTION
    foot.priority = FOOT_PRIORITY
    foot.solimp = (*FOOT_SOLIMP, 0.5, 2.0)


def go1_mechanism_spec() -> mujoco.MjSpec:
    """The bare Go1 mechanism (bodies, joints, collision geoms, options); no actuators, sensors,
    keyframes or terrain. :func:`go1_spec` adds those."""
    spec = mujoco.MjSpec()
    spec.modelname = "go1_proprio_safe"
    spec.compiler.degree = False
    spec.option.timestep = TIMESTEP
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = IMPRATIO
    trunk = spec.worldbody.add_body(name="trunk", pos=(0.0, 0.0, rest_height("stand")))
    trunk.add_freejoint(name="floating_base")
    _set_inertial(trunk, trunk_inertial())
    _collision_geom(trunk, name="trunk_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=TRUNK_HALF_SIZE)
    trunk.add_site(name="imu", pos=(0.0, 0.0, 0.0))
    for leg in range(4):
        _add_leg(trunk, leg)
    return spec


def _add_keyframes(spec: mujoco.MjSpec) -> None:
    """Keyframes ``stand`` and ``lying`` at rest on flat ground at z = 0 (level trunk)."""
    for pose in POSES:
        qpos = np.concatenate([[0.0, 0.0, rest_height(pose), 1.0, 0.0, 0.0, 0.0], pose_q(pose)])
        spec.add_key(name=pose, qpos=qpos)


def go1_spec(scene: Optional[Scene] = None) -> mujoco.MjSpec:
    """The Go1 model written here as an :class:`mujoco.MjSpec`: mechanism, torque motors
    (gear 1, ctrlrange = the URDF effort limits), onboard sensors (see
    :func:`~proprio_safe.sim.instrument.instrument_go1_spec`), keyframes ``stand`` and ``lying``
    and, if ``scene`` is given, its terrain."""
    spec = go1_mechanism_spec()
    instrument_go1_spec(spec)
    _add_keyframes(spec)
    if scene is not None:
        scene.add_to_spec(spec)
    return spec


def build_model(
    scene: Union[Scene, str, None] = None,
    model_path: Union[str, os.PathLike, None] = None,
) -> mujoco.MjModel:
    """Compile a Go1 model with the scene's terrain.

    Args:
        scene: a :class:`Scene`, a scene name/path for ``load_scene``, or None for no terrain.
        model_path: None for the model written here; else a path to any Go1 MJCF that uses the
            standard joint names, which is adapted by
            :func:`~proprio_safe.sim.instrument.load_foreign_go1_spec`.
    """
    if isinstance(scene, (str, os.PathLike)):
        scene = load_scene(scene)
    if model_path is None:
        return go1_spec(scene).compile()
    spec = load_foreign_go1_spec(model_path)
    if scene is not None:
        scene.add_to_spec(spec)
    return spec.compile()


def leg_inertials() -> Dict[str, Inertial]:
    """Every composed body inertial by body name (for inspection and tests)."""
    out = {"trunk": trunk_inertial()}
    for leg, name in enumerate(LEG_NAMES):
        out[f"{name}_hip"] = hip_inertial(leg)
        out[f"{name}_thigh"] = thigh_inertial(leg)
        out[f"{name}_calf"] = calf_inertial()
    return out
