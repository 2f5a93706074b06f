"""A foreign Go1 model: a menagerie-style Go1 MJCF with soft feet, written from the Go1's
published numbers rather than from the project's own model.

It differs from :func:`~proprio_safe.sim.go1_model.go1_spec` the way the models users load do:
position actuators (the adapter replaces them by torque motors), foot geoms named FR..RL,
capsule legs, no sensors, and **soft feet**: the foot spheres carry a wide contact impedance
(``solimp="0.015 1 0.031"``, elliptic cones, ``impratio=100``), so the sole sinks under load
and rolls, as a rubber Go1 foot does. The estimation experiments use it as
the "foreign" model (``proprio-safe experiment sensors``); any other MJCF path works the same way
through ``model_path``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Union

__all__ = ["menagerie_like_mjcf", "write_menagerie_like_mjcf"]


_MEN_HIP_POS = {"FR": "0.1881 -0.04675 0", "FL": "0.1881 0.04675 0",
                "RR": "-0.1881 -0.04675 0", "RL": "-0.1881 0.04675 0"}
_MEN_HIP_COM = {"FR": "-0.0049166 0.00762615 -8.865e-05", "FL": "-0.0049166 -0.00762615 -8.865e-05",
                "RR": "0.0049166 0.00762615 -8.865e-05", "RL": "0.0049166 -0.00762615 -8.865e-05"}
_MEN_HIP_QUAT = {"FR": "0.507341 0.514169 0.495027 0.482891",
                 "FL": "0.482891 0.495027 0.514169 0.507341",
                 "RR": "0.495027 0.482891 0.507341 0.514169",
                 "RL": "0.514169 0.507341 0.482891 0.495027"}
_MEN_THIGH_QUAT = {"FR": "0.65243 -0.0272313 0.0775126 0.753383",
                   "FL": "0.753383 0.0775126 -0.0272313 0.65243"}


def _menagerie_like_leg(leg: str) -> str:
    """One leg's bodies (hip, thigh, calf, foot) under the trunk, at the leg's hip offset."""
    side = -1.0 if leg[1] == "R" else 1.0
    thigh_quat = _MEN_THIGH_QUAT["FR" if side < 0 else "FL"]
    return f"""
      <body name="{leg}_hip" pos="{_MEN_HIP_POS[leg]}">
        <inertial mass="0.68" pos="{_MEN_HIP_COM[leg]}" quat="{_MEN_HIP_QUAT[leg]}"
                  diaginertia="0.000734064 0.000468438 0.000398719"/>
        <joint name="{leg}_hip_joint" class="abduction"/>
        <geom type="cylinder" size="0.046 0.02" pos="0 {side * 0.045} 0" zaxis="0 1 0"/>
        <body name="{leg}_thigh" pos="0 {side * 0.08} 0">
          <inertial mass="1.009" pos="-0.00304722 {-side * 0.019315} -0.0305004"
                    quat="{thigh_quat}" diaginertia="0.00478717 0.00460903 0.000709268"/>
          <joint name="{leg}_thigh_joint" class="hip"/>
          <geom type="capsule" size="0.015" fromto="-0.02 0 0 -0.02 0 -0.16"/>
          <body name="{leg}_calf" pos="0 0 -0.213">
            <inertial mass="0.195862" pos="0.00429862 0.000976676 -0.146197"
                      quat="0.691246 0.00357467 0.00511118 0.722592"
                      diaginertia="0.00149767 0.00148468 3.58427e-05"/>
            <joint name="{leg}_calf_joint" class="knee"/>
            <geom type="capsule" size="0.01" fromto="0 0 0 0.02 0 -0.13"/>
            <geom type="capsule" size="0.01" fromto="0.02 0 -0.13 0 0 -0.2"/>
            <geom name="{leg}" class="foot"/>
            <site name="{leg}" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>"""


def menagerie_like_mjcf() -> str:
    """The MJCF text of the menagerie-style soft-foot Go1 (trunk at 0.27 m in its ``home`` key)."""
    legs = "".join(_menagerie_like_leg(leg) for leg in ("FR", "FL", "RR", "RL"))
    actuators = "".join(
        f'<position class="{cls}" name="{leg}_{part}" joint="{leg}_{part}_joint"/>'
        for leg in ("FR", "FL", "RR", "RL")
        for part, cls in (("hip", "abduction"), ("thigh", "hip"), ("calf", "knee"))
    )
    return f"""<mujoco model="go1_menagerie_like">
  <compiler angle="radian" autolimits="true"/>
  <option cone="elliptic" impratio="100"/>
  <default>
    <default class="go1">
      <geom friction="0.6" margin="0.001" condim="1"/>
      <joint axis="0 1 0" damping="2" armature="0.01" frictionloss="0.2"/>
      <position kp="100" forcerange="-23.7 23.7"/>
      <default class="abduction">
        <joint axis="1 0 0" damping="1" range="-0.863 0.863"/>
        <position ctrlrange="-0.863 0.863"/>
      </default>
      <default class="hip">
        <joint range="-0.686 4.501"/>
        <position ctrlrange="-0.686 4.501"/>
      </default>
      <default class="knee">
        <joint range="-2.818 -0.888"/>
        <position forcerange="-35.55 35.55" ctrlrange="-2.818 -0.888"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.023" pos="0 0 -0.213" priority="1" solimp="0.015 1 0.031"
              condim="6" friction="0.8 0.02 0.01"/>
      </default>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <body name="trunk" pos="0 0 0.445" childclass="go1">
      <inertial mass="5.204" pos="0.0223 0.002 -0.0005"
                quat="-0.00342088 0.705204 0.000106698 0.708996"
                diaginertia="0.0716565 0.0630105 0.0168101"/>
      <freejoint/>
      <geom type="box" size="0.125 0.04 0.057"/>
      <geom type="cylinder" size="0.058 0.125" pos="0 0.04 0" zaxis="1 0 0"/>
      <geom type="cylinder" size="0.058 0.125" pos="0 -0.04 0" zaxis="1 0 0"/>
      <site name="imu" pos="0 0 0"/>{legs}
    </body>
  </worldbody>
  <actuator>{actuators}</actuator>
  <keyframe>
    <key name="home" qpos="0 0 0.27 1 0 0 0 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8"
         ctrl="0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8 0 0.9 -1.8"/>
  </keyframe>
</mujoco>
"""


def write_menagerie_like_mjcf(path: Union[str, os.PathLike]) -> Path:
    """Write :func:`menagerie_like_mjcf` to ``path`` (parents created) and return the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(menagerie_like_mjcf())
    return out
