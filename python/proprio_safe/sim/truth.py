"""Simulation ground truth, kept apart from the proprioceptive
:class:`~proprio_safe.lowlevel.LowState`.

Only scoring, plotting and tests read it; the estimator and controller never see it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GroundTruth:
    """The simulator's exact state at one instant. World frame z up; leg order FR, FL, RR, RL.

    Attributes:
        time_s: simulation time, s.
        base_pos: trunk origin in the world, m, (3,).
        base_quat: trunk orientation (w, x, y, z), body to world, (4,).
        base_lin_vel_world: trunk origin velocity in the world frame, m/s, (3,).
        base_ang_vel_body: trunk angular velocity in the body frame, rad/s, (3,).
        foot_pos_world: foot sphere centres in the world, m, (4, 3).
        foot_contact: whether each foot geom touches a terrain geom (MuJoCo contacts), (4,) bool.
        foot_force_world: force of the terrain on each foot, world frame, N, (4, 3).
        terrain_height_under_base: terrain height at the trunk origin's xy, m.
        applied_torque: joint torques applied in the last physics substep (after the torque
            limits), N m, (12,), motor order.
        pseudo_contact: whether the sensor model was suppressing each foot-force reading, (4,) bool.
    """

    time_s: float
    base_pos: np.ndarray
    base_quat: np.ndarray
    base_lin_vel_world: np.ndarray
    base_ang_vel_body: np.ndarray
    foot_pos_world: np.ndarray
    foot_contact: np.ndarray
    foot_force_world: np.ndarray
    terrain_height_under_base: float
    applied_torque: np.ndarray
    pseudo_contact: np.ndarray

    @property
    def base_height_above_terrain(self) -> float:
        """Trunk origin height above the terrain directly below it, m."""
        return float(self.base_pos[2] - self.terrain_height_under_base)
