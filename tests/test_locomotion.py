"""Closed-loop locomotion in MuJoCo: the CBF-MPC controller trots, turns, climbs ramps and
switches gaits, on its own state estimates (the default) and on supplied ground truth.

Every walk is seeded; assertions are physical outcomes scored against the simulator's truth.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from foreign_go1 import menagerie_like_mjcf
from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command
from proprio_safe.experiments.walk import run_walk
from proprio_safe.lowlevel import TORQUE_LIMITS
from proprio_safe.route import Route, Segment

BODY_HEIGHT = 0.28

FLAT_COMMANDS = {
    "in_place": (0.0, 0.0, 0.0),
    "forward_0.5": (0.5, 0.0, 0.0),
    "forward_1.0": (1.0, 0.0, 0.0),
    "backward_0.3": (-0.3, 0.0, 0.0),
    "lateral_0.3": (0.0, 0.3, 0.0),
    "yaw_1.0": (0.0, 0.0, 1.0),
}


def _close(measured: float, commanded: float) -> bool:
    """Within 10 % of the command or 0.05 (m/s or rad/s), whichever is larger."""
    return abs(measured - commanded) <= max(0.1 * abs(commanded), 0.05)


def _assert_tracked(result: dict, cmd: tuple[float, float, float]) -> None:
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    v = result["mean_velocity"]
    for key, want in zip(("vx", "vy", "wz"), cmd):
        assert _close(v[key], want), f"{key}: {v[key]:.3f} vs command {want}"
    assert abs(result["base_height_mean_m"] - BODY_HEIGHT) <= 0.02, result["base_height_mean_m"]
    assert result["max_abs_torque_nm"] <= float(np.max(TORQUE_LIMITS)) + 1e-9


@pytest.mark.parametrize("name", list(FLAT_COMMANDS))
def test_trots_20s_on_flat_ground_tracking_the_command_on_estimates(name):
    cmd = FLAT_COMMANDS[name]
    result = run_walk(
        "flat", command=Command(vx=cmd[0], vy=cmd[1], yaw_rate=cmd[2]), seconds=20.0, seed=1
    )
    assert result["state_source"] == "estimate"
    _assert_tracked(result, cmd)


@pytest.mark.parametrize("name", ["forward_0.5", "yaw_1.0"])
def test_trots_on_flat_ground_with_the_state_supplied_from_truth(name):
    cmd = FLAT_COMMANDS[name]
    result = run_walk(
        "flat",
        command=Command(vx=cmd[0], vy=cmd[1], yaw_rate=cmd[2]),
        seconds=20.0,
        config=ControllerConfig(state_source="truth"),
        seed=2,
    )
    assert result["state_source"] == "truth"
    _assert_tracked(result, cmd)


@pytest.mark.parametrize("scene", ["ramp10", "ramp15", "ramp20"])
def test_walks_up_and_down_a_ramp_at_0_4_mps(scene):
    # The ramp rises from x = 1.5 m, has a plateau, and is back at the floor from x = 9.5 m.
    result = run_walk(scene, command=Command(vx=0.4), seconds=27.0, seed=3)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["final_position"][0] > 9.8, result["final_position"]
    assert _close(result["mean_velocity"]["vx"], 0.4 * math.cos(math.radians(10)))


def test_crosses_paper_slopes_at_0_4_mps(paper_slopes_walk):
    # the session's 22 s walk (seed 4); its first 20 s are this test's 20 s walk, tick for tick
    result = paper_slopes_walk
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["x_after_20_s"] > 6.0, result["x_after_20_s"]


def test_crosses_unstructured_terrain_at_0_4_mps():
    result = run_walk("unstructured", command=Command(vx=0.4), seconds=20.0, seed=4)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["final_position"][0] > 6.0, result["final_position"]


def test_same_controller_walks_a_foreign_go1_model(tmp_path):
    path = tmp_path / "go1_menagerie_like.xml"
    path.write_text(menagerie_like_mjcf())
    result = run_walk("flat", command=Command(vx=0.4), seconds=12.0, model_path=str(path), seed=5)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert _close(result["mean_velocity"]["vx"], 0.4)


def test_switches_gaits_stand_trot_walk_stand_while_moving():
    route = Route(
        (
            Segment(2.0, Command(gait="stand")),
            Segment(4.0, Command(vx=0.3, gait="trot")),
            Segment(6.0, Command(vx=0.2, gait="walk")),
            Segment(4.0, Command(vx=0.2, gait="trot")),
            Segment(3.0, Command(gait="stand")),
        )
    )
    result = run_walk("flat", route=route, seconds=route.duration, seed=6)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["final_position"][0] > 2.0


def test_paces_on_flat_ground():
    # The pace stands on one side at a time: its local roll rows are released (a line support
    # cannot hold roll both ways), so the slope barrier does not fight the gait's sway.
    result = run_walk("flat", command=Command(vx=0.2, gait="pace"), seconds=8.0, seed=7)
    assert result["state_source"] == "estimate"
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert _close(result["mean_velocity"]["vx"], 0.2)
    assert result["qp_relaxed_count"] == 0
