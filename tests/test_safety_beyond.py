"""Safety beyond the paper (issue 12): states outside the model never raise mid-walk, feet that
find no ground mark drop cells, the `measured` hazard preset, and cliff scenes of every
documented height. Closed loop in MuJoCo on the controller's estimates, seeded; outcomes from
the simulator's truth."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from proprio_safe.config import ConfigError, ControllerConfig, SafetyConfig
from proprio_safe.controller import Command
from proprio_safe.experiments.safety import (
    UNMAPPED_EDGE_X,
    cliff_scene,
    ledge_scene,
    run_unmapped_drop,
    unmapped_drop_scene,
)
from proprio_safe.experiments.walk import run_walk
from proprio_safe.route import Route, Segment


def test_walking_off_the_side_of_a_ramp_it_crosses_at_an_angle_records_a_fall_without_raising():
    # Up the 15 deg ramp at 25 deg from its axis: the robot walks off the ramp's unmapped side
    # 0.4-0.6 m above the ground. The controller degrades (never raises) and the walk's JSON
    # says it fell.
    route = Route((Segment(1.0, Command()), Segment(math.radians(25) / 0.5, Command(yaw_rate=0.5)),
                   Segment(10.0, Command(vx=0.6))))
    result = run_walk("ramp15", route=route, seconds=route.duration, seed=1)
    assert result["fell"] is True and result["fell_at_s"] is not None
    assert result["final_position"][1] > 1.4  # beyond the ramp's side (y = 1.5)
    json.dumps(result)


@pytest.mark.parametrize("seed, height_m", [(1, 0.3), (2, 0.8)])
def test_an_unmapped_drop_stops_the_robot_on_the_plateau_and_it_turns_away_and_walks_on(
    seed, height_m
):
    # A foot finds no ground past the never-mapped edge: the cells ahead become drops at once
    # (provisionally), the other legs are put down or leave the edge, the foot probes down to the
    # probe depth, finds nothing and the drop is confirmed; the global CBF backs the body off,
    # then the commanded turn and walk away are possible.
    result = run_unmapped_drop(seed, height_m)
    u = result["unmapped"]
    assert not result["fell"], u
    assert u["ground_misses"] >= 1 and u["drop_cells"] > 10, u
    assert u["min_margin_m"] > 0.05, u  # the trunk origin stayed on the plateau
    # Only the probing foot went past the edge: fully extended below it when the drop is
    # called, it swings out over the void (up to 0.27 m) on its way back (docs/step_capability.md).
    assert u["min_foot_margin_m"] > -0.3, u
    assert u["final_speed_mps"] < 0.15, u
    assert u["walked_away_m"] > 0.5, u


@pytest.mark.parametrize("seed", [0, 2])
def test_an_unmapped_0_1_m_step_down_is_probed_and_walked_down_with_the_default_safety(seed):
    # Never mapped, 10 cm below the plateau: the first foot over the edge finds no ground where
    # the plane says, probes down (the cells ahead provisionally drops, the body braked), finds
    # it loaded within the step-down depth and writes it into the map: a step, not a drop.
    from proprio_safe.experiments.safety import run_ledge

    r = run_ledge("down", 0.1, 0.4, seed, cbf=True)
    assert not r["fell"] and r["crossed"], r
    assert r["ground_probes"] >= 1 and r["steps_down_found"] >= 1, r
    assert r["ground_misses"] == 0, r


def test_the_measured_preset_is_the_default_and_the_paper_experiments_run_the_paper_preset():
    from proprio_safe.experiments.safety import paper_config

    assert ControllerConfig().safety.preset == "measured"
    assert paper_config().safety.preset == "paper"
    assert paper_config().replace(safety=ControllerConfig().safety) == ControllerConfig()


def test_a_0_1_m_ledge_mapped_from_below_is_walked_down_without_a_fall_at_30_deg():
    # Below the step-down capability (0.125 m at 0.4 m/s); mapped from below it measures up to
    # ~0.13 m, under the step-down threshold (0.1375 m). The feet stepping down just past the
    # edge land on unknown cells near known lower ones: not a miss (it was, and the recovery
    # fell).
    from proprio_safe.experiments.safety import run_cliff

    result = run_cliff(3, cbf=True, heading_deg=30.0, config=ControllerConfig(),
                       scene=cliff_scene(0.1))
    assert not result["fell"], result["cliff"]["fell_phase"]
    approach = result["cliff"]["approach"]
    assert approach["hazard_fraction"] == 0.0, approach
    assert approach["min_foot_margin_front_m"] < -0.1, approach  # the front feet stepped down


@pytest.mark.parametrize("seed, height_m, heading_deg", [(0, 0.4, 30.0), (0, 0.3, 0.0)])
def test_a_ledge_above_the_capability_stops_the_robot_with_its_feet_5_cm_from_both_edges(
    seed, height_m, heading_deg
):
    # Mapped from below the lower ground is known from 0.15-0.45 m past the edges, the top
    # near them not at all: S' is set back from the unknown run's near end. Before, the feet
    # came within 3.8-4.2 cm of an edge in the walk towards the left edge in these two runs.
    from proprio_safe.experiments.safety import run_cliff

    result = run_cliff(seed, cbf=True, heading_deg=heading_deg, config=ControllerConfig(),
                       scene=cliff_scene(height_m))
    assert not result["fell"], result["cliff"]["fell_phase"]
    approach, left = result["cliff"]["approach"], result["cliff"]["left"]
    assert approach["min_foot_margin_front_m"] >= 0.05, approach
    assert approach["final_speed_mps"] < 0.15, approach
    assert min(left["min_foot_margin_front_m"], left["min_foot_margin_left_m"]) >= 0.05, left
    assert left["final_speed_mps"] < 0.15, left


def test_unmapped_drop_and_ledge_scenes_have_their_edges_where_documented():
    sc = unmapped_drop_scene(0.8)
    assert sc.height_at(0.0, 0.0) == pytest.approx(0.8)
    assert sc.height_at(UNMAPPED_EDGE_X + 0.05, 0.0) == pytest.approx(0.0)
    down, up = ledge_scene("down", 0.2), ledge_scene("up", 0.2)
    assert down.height_at(1.45, 0.0) == pytest.approx(0.2) and down.height_at(1.55, 0.0) == 0.0
    assert up.height_at(0.95, 0.0) == 0.0 and up.height_at(1.05, 0.0) == pytest.approx(0.2)
    with pytest.raises(ValueError, match="direction"):
        ledge_scene("sideways", 0.2)


def test_cliff_scene_keeps_the_landing_above_0_8_m_and_accepts_low_ledges():
    ref, high, low = cliff_scene(0.8), cliff_scene(1.2), cliff_scene(0.1)
    assert high.spawn == ref.spawn and high.cliff_edges == ref.cliff_edges
    # The collection route's turn onto the plateau (-0.6, -2.25) is on the landing, level with
    # the plateau, at every height.
    for sc, h in ((ref, 0.8), (high, 1.2), (low, 0.1)):
        assert sc.height_at(-0.6, -2.25) == pytest.approx(h)
        assert sc.height_at(1.0, -1.0) == pytest.approx(h)
    with pytest.raises(ValueError, match="height_m"):
        cliff_scene(0.05)


def test_safety_preset_is_checked_and_reaches_the_core():
    with pytest.raises(ConfigError, match="safety.preset"):
        SafetyConfig(preset="fast").validate()
    from proprio_safe.controller import Controller

    cfg = ControllerConfig()
    measured = cfg.replace(safety=dataclasses.replace(cfg.safety, preset="measured"))
    Controller(measured)  # builds
    d = cfg.to_dict()
    d["safety"]["preset"] = "fast"
    from proprio_safe import _core

    with pytest.raises(ValueError, match="safety.preset"):
        _core.Controller(d)


def test_map_state_plot_draws_known_and_drop_cells(tmp_path):
    import imageio.v3 as iio

    from proprio_safe.viz.safety_plots import plot_map_states

    ny, nx = 80, 100
    heights = np.zeros((ny, nx))
    known = np.zeros((ny, nx), bool)
    known[20:60, 10:50] = True
    drop = np.zeros((ny, nx), bool)
    drop[20:60, 50:56] = True
    arrays = {"heights": heights, "known": known, "drop": drop, "x0": -2.0, "y0": -2.0,
              "resolution": 0.05}
    out = plot_map_states(arrays, tmp_path / "m" / "map.png", trajectory=[[0, 0], [1, 0]])
    image = iio.imread(out)
    assert image.shape[0] > 300 and image[..., :3].std() > 10.0
    red = (image[..., 0] > 200) & (image[..., 1] < 60) & (image[..., 2] < 60)
    assert red.sum() > 100
    with pytest.raises(ValueError, match="map_arrays.drop"):
        plot_map_states({k: v for k, v in arrays.items() if k != "drop"}, tmp_path / "x.png")


def test_a_1_0_m_cliff_runs_its_collection_route_and_the_paper_preset_stops_before_the_edge():
    # Seed 13 fell during the collection route before the landing was kept above 0.8 m.
    from proprio_safe.experiments.safety import run_cliff

    result = run_cliff(13, cbf=True, heading_deg=0.0, scene=cliff_scene(1.0))
    assert not result["fell"], result["cliff"]["fell_phase"]
    approach = result["cliff"]["approach"]
    assert approach["hazard_fraction"] > 0.3, approach
    assert approach["min_margin_to_edge_m"] >= 0.05 and approach["min_foot_margin_front_m"] >= 0.0
    assert approach["final_speed_mps"] < 0.15, approach


def test_the_measured_preset_stops_before_a_0_2_m_ledge_the_paper_preset_would_walk_off():
    # 0.2 m is above the measured step-down capability (0.125 m at 0.4 m/s) and far below
    # Table I's 0.5 m.
    from proprio_safe.experiments.safety import run_cliff

    cfg = ControllerConfig()
    cfg = cfg.replace(safety=dataclasses.replace(cfg.safety, preset="measured"))
    result = run_cliff(11, cbf=True, heading_deg=0.0, config=cfg, scene=cliff_scene(0.2))
    assert not result["fell"], result["cliff"]["fell_phase"]
    approach = result["cliff"]["approach"]
    assert approach["hazard_fraction"] > 0.3, approach
    assert approach["min_foot_margin_front_m"] >= 0.05, approach
    assert approach["final_speed_mps"] < 0.15, approach
