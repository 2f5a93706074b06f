"""Safety experiments in MuJoCo (paper Sec. V-D): global CBFs at the cliff, local CBFs on a slope,
no invented hazards on walkable terrain, and CBF relaxation when the rows conflict.

The cliff and slope runs use the paper's safety preset (``safety.preset = "paper"``, Table I's
defaults; ``run_cliff``'s default), the walks on walkable terrain the default configuration; all
use the controller's own estimates (no ground
truth), and fixed seeds; outcomes are scored from the simulator's truth. Cliff margins are signed
horizontal distances of the trunk origin (and of the feet) to the declared edges, positive on the
plateau side, per phase of the run (the collection route walks on the low side on purpose).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from proprio_safe.config import ControllerConfig, MpcConfig, SafetyConfig
from proprio_safe.controller import Command
from proprio_safe.experiments.acceptance import CLIFF_RUNS as ACCEPTANCE_CLIFF_RUNS
from proprio_safe.experiments.safety import (
    LOCAL_TOLERANCE_DEG,
    LOCAL_UNBOUNDED_EXCESS_DEG,
    MAX_LEFT_FINAL_MARGIN_M,
    MIN_HAZARD_FRACTION,
    MIN_LEFT_PROGRESS_M,
    MIN_MARGIN_M,
    STOPPED_MPS,
    cliff_scene,
    run_cliff,
    run_local_safety,
)
from proprio_safe.experiments.walk import run_walk
from proprio_safe.lowlevel import TORQUE_LIMITS

#: Ten seeded cliff runs, the approach headings (deg from the edge normal) cycling -30, 0, +30.
CLIFF_RUNS = ACCEPTANCE_CLIFF_RUNS


def test_without_cbfs_the_robot_walks_over_the_front_edge_and_falls():
    result = run_cliff(0, cbf=False, heading_deg=0.0)
    cliff = result["cliff"]
    approach = cliff["approach"]
    assert result["fell"] and cliff["fell_phase"] == "approach", cliff["fell_phase"]
    assert approach["hazard_fraction"] == 0.0  # the search is off with the global CBF
    # The front feet went past the edge and the trunk origin came closer to it than the CBF ever
    # lets it (the run ends at the fall, when the trunk tips over the edge).
    assert approach["min_foot_margin_front_m"] < -0.1, approach
    assert approach["min_margin_front_m"] < MIN_MARGIN_M, approach
    assert result["safety"]["min_margin_to_edge_m"] < MIN_MARGIN_M  # the walk JSON says so too


@pytest.mark.parametrize("seed, heading_deg", CLIFF_RUNS)
def test_with_cbfs_the_robot_stops_before_the_front_edge_then_walks_left_to_the_left_edge(
    seed, heading_deg
):
    result = run_cliff(seed, cbf=True, heading_deg=heading_deg)
    cliff = result["cliff"]
    assert not result["fell"], f"fell at {result['fell_at_s']} s in the {cliff['fell_phase']}"
    approach, left = cliff["approach"], cliff["left"]
    # Approach: the hazard was found and the robot stopped short of the edge.
    assert approach["hazard_fraction"] > MIN_HAZARD_FRACTION, approach
    assert approach["min_margin_to_edge_m"] >= MIN_MARGIN_M, approach
    assert approach["min_foot_margin_front_m"] >= 0.0, approach
    assert approach["final_speed_mps"] < STOPPED_MPS, approach
    # Turned left: it moved again along the front edge and stopped at the left boundary.
    assert left["final_xy"][1] - left["start_xy"][1] > MIN_LEFT_PROGRESS_M, left
    assert left["min_margin_to_edge_m"] >= MIN_MARGIN_M, left
    assert min(left["min_foot_margin_front_m"], left["min_foot_margin_left_m"]) >= 0.0, left
    assert left["final_margin_left_m"] <= MAX_LEFT_FINAL_MARGIN_M, left
    assert left["final_speed_mps"] < STOPPED_MPS, left
    # The walk JSON's margin (scored from the first tick on the plateau) agrees.
    assert result["safety"]["min_margin_to_edge_m"] >= MIN_MARGIN_M, result["safety"]
    assert result["safety"]["hazard_detected"]


def test_with_cbfs_the_robot_stops_before_a_0_55_m_drop_just_above_the_hazard_threshold():
    # Table I's h_thr is 0.5 m: the drop is a hazard, and the stopped robot stands nearer to the
    # edge cell than l_min (the controller keeps searching from the robot while it holds it).
    result = run_cliff(1, cbf=True, heading_deg=0.0, scene=cliff_scene(0.55))
    cliff = result["cliff"]
    assert not result["fell"], f"fell at {result['fell_at_s']} s in the {cliff['fell_phase']}"
    approach = cliff["approach"]
    assert approach["hazard_fraction"] > MIN_HAZARD_FRACTION, approach
    assert approach["min_margin_to_edge_m"] >= MIN_MARGIN_M, approach
    assert approach["min_foot_margin_front_m"] >= 0.0, approach
    assert approach["final_speed_mps"] < STOPPED_MPS, approach


def test_cliff_scene_variant_keeps_the_layout_and_rejects_a_bad_height():
    low, ref = cliff_scene(0.55), cliff_scene(0.8)
    assert low.spawn == ref.spawn and low.cliff_edges == ref.cliff_edges
    assert low.height_at(1.0, -1.0) == pytest.approx(0.55)
    assert low.height_at(-0.6, -2.5) == pytest.approx(0.55)  # the ramp's top landing
    with pytest.raises(ValueError, match="height_m"):
        cliff_scene(0.05)


@pytest.mark.parametrize("axis", ["pitch", "roll"])
def test_local_cbfs_hold_an_attitude_commanded_20_deg_off_the_slope_within_delta(axis):
    with_cbf = run_local_safety(0, True, axis=axis, offset_deg=20.0)
    without_cbf = run_local_safety(0, False, axis=axis, offset_deg=20.0)
    assert not with_cbf["fell"] and not without_cbf["fell"]
    delta = with_cbf["delta_deg"]
    assert delta == pytest.approx(10.0)
    assert with_cbf["max_error_deg"] <= delta + LOCAL_TOLERANCE_DEG, with_cbf["max_error_deg"]
    # Without the local CBFs the body follows the command, 20 deg away from the slope.
    assert without_cbf["mean_error_deg"] > delta + LOCAL_UNBOUNDED_EXCESS_DEG, (
        without_cbf["mean_error_deg"])


def _walk_config(cbf: bool) -> ControllerConfig:
    # The default preset ("measured", whose step-local measure must not flag slopes either).
    return ControllerConfig(safety=SafetyConfig(global_cbf=cbf, local_cbf=cbf))


@pytest.mark.parametrize("scene, seconds, min_x", [("flat", 8.0, 2.5), ("paper_slopes", 22.0, 8.6)])
def test_no_hazard_is_invented_on_walkable_terrain(scene, seconds, min_x, paper_slopes_walk):
    if scene == "paper_slopes":
        # the session's walk is exactly this run: seed 4, 22 s, the default (CBFs on) config
        assert _walk_config(True) == ControllerConfig()
        with_cbf = paper_slopes_walk
    else:
        with_cbf = run_walk(scene, command=Command(vx=0.4), seconds=seconds, seed=4,
                            config=_walk_config(True))
    without_cbf = run_walk(scene, command=Command(vx=0.4), seconds=seconds, seed=4,
                           config=_walk_config(False))
    assert not with_cbf["fell"] and not without_cbf["fell"]
    assert with_cbf["safety"]["hazard_detected"] is False
    assert with_cbf["safety"]["cbf_active_fraction"] == 0.0
    x_on, x_off = with_cbf["final_position"][0], without_cbf["final_position"][0]
    assert x_on > min_x, x_on
    assert abs(x_on - x_off) <= 0.03, (x_on, x_off)


def test_veering_fast_into_the_front_edge_from_close_relaxes_the_cbf_with_finite_commands():
    # After stopping at the front edge and turning left, the robot is commanded 1.2 m/s forward
    # while turning right at 1 rad/s: its direction sweeps onto the edge 0.4 m away at a speed
    # the barrier cannot absorb in one MPC step, so the CBF rows conflict with the dynamics.
    result = run_cliff(0, cbf=True, heading_deg=-30.0, left_s=3.0,
                       left_command=Command(vx=1.2, yaw_rate=-1.0))
    cliff = result["cliff"]
    assert cliff["left"]["qp_relaxed"] > 0, cliff["left"]
    assert result["qp_relaxed_count"] >= cliff["left"]["qp_relaxed"]
    assert result["safety"]["qp_relaxed_count"] == result["qp_relaxed_count"]
    # Forces within the QP's bounds (normal force <= f_max, friction pyramid, rotated by a
    # slightly tilted estimated plane) and torques within the motor limits: all finite.
    mpc = MpcConfig()
    force_bound = mpc.f_max * math.sqrt(1.0 + 2.0 * mpc.mu**2)
    assert math.isfinite(cliff["max_abs_force_n"]) and cliff["max_abs_force_n"] <= force_bound
    assert math.isfinite(result["max_abs_torque_nm"])
    assert result["max_abs_torque_nm"] <= float(np.max(TORQUE_LIMITS)) + 1e-9


def _fake_cliff_result(cbf: bool, x_end: float, fell: bool) -> dict:
    t = np.linspace(0.0, 20.0, 201)
    x = np.where(t < 10.0, 2.5, 0.9 + (x_end - 0.9) * (t - 10.0) / 10.0)
    y = np.where(t < 10.0, -3.0 + 0.45 * t, -0.2)
    return {
        "fell": fell,
        "cliff": {
            "cbf": cbf,
            "phases": {"approach_s": 10.0, "turn_s": 15.0, "left_s": 16.0, "end_s": 20.0},
            "trajectory": np.stack([t, x, y], axis=1).tolist(),
            "hazards": [[12.0, 2.38, -0.2, 0.0, 1.97, -0.2, 0.7]] if cbf else [],
        },
    }


def test_top_view_plot_draws_cliff_runs_and_names_a_result_without_a_cliff_block(tmp_path):
    import imageio.v3 as iio

    from proprio_safe.sim.scene import load_scene
    from proprio_safe.viz.safety_plots import plot_cliff_top_view

    scene = load_scene("cliff")
    results = {"with_cbf": _fake_cliff_result(True, 1.8, False),
               "without_cbf": _fake_cliff_result(False, 2.2, True)}
    out = plot_cliff_top_view(results, tmp_path / "plots" / "top.png", scene)
    image = iio.imread(out)
    assert image.shape[0] > 400 and image.shape[1] > 400
    assert image[..., :3].std() > 10.0  # not a blank canvas
    with pytest.raises(ValueError, match="results.broken"):
        plot_cliff_top_view({"broken": {"fell": False}}, tmp_path / "x.png", scene)
