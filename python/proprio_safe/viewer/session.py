"""The simulated robot the viewer drives: simulator, controller and teleop state, stepped tick by
tick, without any window (the app loop and the tests share it)."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace
from typing import Any, Optional

import numpy as np

from ..config import ControllerConfig
from ..controller import Controller
from ..experiments.walk import quat_to_rotation, scene_base_state
from ..sim import Go1Sim
from ..sim.scene import Scene
from .keys import Teleop, apply_key


def with_cbf(config: ControllerConfig, on: bool) -> ControllerConfig:
    """``config`` with the global and local CBF rows switched ``on`` or off."""
    return config.replace(safety=dataclasses.replace(config.safety, global_cbf=on, local_cbf=on))


class Session:
    """A Go1 on a scene under the controller, commanded by :class:`Teleop` keys.

    Args:
        scene: the scene.
        config: the controller configuration (its ``state_source`` decides what the controller
            is fed; its CBF switches give the starting state of the ``B`` toggle).
        model_path: another Go1 MJCF with the standard names.
        seed: seed of the sensor noise.
    """

    def __init__(self, scene: Scene, config: ControllerConfig, *,
                 model_path: Optional[str] = None, seed: int = 0) -> None:
        self.scene = scene
        self.config = config.validate()
        self.sim = Go1Sim(scene, model_path=model_path, seed=seed)
        cbf = self.config.safety.global_cbf or self.config.safety.local_cbf
        self.teleop = Teleop(cbf=cbf)
        self.controller = Controller(with_cbf(self.config, cbf))
        self.fell = False
        self.ticks = 0
        self.reset()

    def reset(self) -> None:
        """Robot back at the scene's spawn standing, controller restarted, command zeroed
        (the CBF switch is kept)."""
        self.state = self.sim.reset()
        self.controller.reset(self.state, position=self.sim.base_truth()[0])
        self.teleop = Teleop(cbf=self.teleop.cbf)
        self.fell = False
        self.status = self.controller.status().to_dict()

    def press(self, key: int) -> None:
        """Applies key ``key`` (GLFW code) and serves a reset or CBF toggle it asks for."""
        self.teleop = apply_key(self.teleop, key)
        if self.teleop.reset_requested:
            self.reset()
        if self.teleop.cbf_changed:
            self._rebuild_controller()
            self.teleop = dataclasses.replace(self.teleop, cbf_changed=False)

    def _rebuild_controller(self) -> None:
        # The Rust controller fixes its CBF rows at construction: a new one starts at the current
        # estimate (its map starts empty again).
        position = np.asarray(self.status["estimate_position"], dtype=float)
        self.controller = Controller(with_cbf(self.config, self.teleop.cbf))
        self.controller.reset(self.state, position=position)
        self.status = self.controller.status().to_dict()

    @property
    def running(self) -> bool:
        """The simulation advances (not paused, not fallen)."""
        return not (self.teleop.paused or self.fell)

    def step(self) -> None:
        """One control tick (0.002 s) under the current command; a fall freezes the session."""
        base = None
        if self.config.state_source == "truth":
            pos, quat, vel, omega = self.sim.base_truth()
            base = scene_base_state(self.scene, SimpleNamespace(
                base_pos=pos, base_quat=quat, base_lin_vel_world=vel, base_ang_vel_body=omega))
        motor = self.controller.step(self.state, self.teleop.command, base)
        self.state = self.sim.step(motor)
        self.ticks += 1
        if self.sim.fell():
            self.fell = True

    def refresh_status(self) -> dict[str, Any]:
        """Reads the controller's status of the last tick (kept in :attr:`status`)."""
        self.status = self.controller.status().to_dict()
        return self.status

    def true_velocity_body(self) -> tuple[float, float, float]:
        """The simulator's trunk velocity in the body frame: vx, vy (m/s) and yaw rate (rad/s)."""
        _, quat, vel, omega = self.sim.base_truth()
        v = quat_to_rotation(quat).T @ vel
        return float(v[0]), float(v[1]), float(omega[2])

    def true_position(self) -> np.ndarray:
        """The simulator's trunk origin, world frame, m."""
        return self.sim.base_truth()[0]

    def heading_deg(self) -> float:
        """The true trunk heading, deg."""
        quat = self.sim.base_truth()[1]
        r = quat_to_rotation(quat)
        return math.degrees(math.atan2(r[1, 0], r[0, 0]))
