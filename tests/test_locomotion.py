"""Closed-loop locomotion in MuJoCo: the CBF-MPC controller trots, turns, climbs ramps and
switches gaits, on its own state estimates (the default) and on supplied ground truth.

Every walk is seeded; assertions are physical outcomes scored against the simulator's truth.
"""

from __future__ import annotations

import numpy as np
import pytest

from foreign_go1 import menagerie_like_mjcf
from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command
from proprio_safe.experiments.acceptance import (
    BODY_HEIGHT_M,
    FLAT_COMMANDS,
    FLAT_SECONDS,
    FLAT_SEED,
    FOREIGN_SECONDS,
    FOREIGN_SEED,
    FOREIGN_SPEED_MPS,
    HEIGHT_TOL_M,
    RAMP_EXPECTED_VX_MPS,
    RAMP_MIN_FINAL_X_M,
    RAMP_SCENES,
    RAMP_SECONDS,
    RAMP_SEED,
    RAMP_SPEED_MPS,
    ROUGH_MIN_FINAL_X_M,
    ROUGH_SECONDS,
    ROUGH_SEED,
    ROUGH_SPEED_MPS,
    close,
)
from proprio_safe.experiments.walk import run_walk
from proprio_safe.lowlevel import TORQUE_LIMITS
from proprio_safe.route import Route, Segment

BODY_HEIGHT = BODY_HEIGHT_M
_close = close


def _assert_tracked(result: dict, cmd: tuple[float, float, float]) -> None:
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    v = result["mean_velocity"]
    for key, want in zip(("vx", "vy", "wz"), cmd):
        assert _close(v[key], want), f"{key}: {v[key]:.3f} vs command {want}"
    assert abs(result["base_height_mean_m"] - BODY_HEIGHT) <= HEIGHT_TOL_M, (
        result["base_height_mean_m"])
    assert result["max_abs_torque_nm"] <= float(np.max(TORQUE_LIMITS)) + 1e-9


@pytest.mark.parametrize("name", list(FLAT_COMMANDS))
def test_trots_20s_on_flat_ground_tracking_the_command_on_estimates(name):
    cmd = FLAT_COMMANDS[name]
    result = run_walk(
        "flat", command=Command(vx=cmd[0], vy=cmd[1], yaw_rate=cmd[2]), seconds=FLAT_SECONDS,
        seed=FLAT_SEED,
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


@pytest.mark.parametrize("scene", RAMP_SCENES)
def test_walks_up_and_down_a_ramp_at_0_4_mps(scene):
    # The ramp rises from x = 1.5 m, has a plateau, and is back at the floor from x = 9.5 m.
    result = run_walk(scene, command=Command(vx=RAMP_SPEED_MPS), seconds=RAMP_SECONDS,
                      seed=RAMP_SEED)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["final_position"][0] > RAMP_MIN_FINAL_X_M, result["final_position"]
    assert _close(result["mean_velocity"]["vx"], RAMP_EXPECTED_VX_MPS)


def test_crosses_paper_slopes_at_0_4_mps(paper_slopes_walk):
    # the session's 22 s walk (seed 4); its first 20 s are this test's 20 s walk, tick for tick
    result = paper_slopes_walk
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["x_after_20_s"] > ROUGH_MIN_FINAL_X_M, result["x_after_20_s"]


def test_crosses_unstructured_terrain_at_0_4_mps():
    result = run_walk("unstructured", command=Command(vx=ROUGH_SPEED_MPS),
                      seconds=ROUGH_SECONDS, seed=ROUGH_SEED)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert result["final_position"][0] > ROUGH_MIN_FINAL_X_M, result["final_position"]


def test_same_controller_walks_a_foreign_go1_model(tmp_path):
    path = tmp_path / "go1_menagerie_like.xml"
    path.write_text(menagerie_like_mjcf())
    result = run_walk("flat", command=Command(vx=FOREIGN_SPEED_MPS), seconds=FOREIGN_SECONDS,
                      model_path=str(path), seed=FOREIGN_SEED)
    assert not result["fell"], f"fell at {result['fell_at_s']} s"
    assert _close(result["mean_velocity"]["vx"], FOREIGN_SPEED_MPS)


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
