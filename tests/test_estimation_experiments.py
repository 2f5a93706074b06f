"""The paper's estimation experiments (Sec. V-A/B/C) against their acceptance targets.

Each experiment records its walk(s) once (fixed seeds) and replays the estimator variants
offline on the same LowState stream; the targets are the ones the experiments report in their
``acceptance`` blocks. The terrain experiment's map and platform targets are checked in the world
frame (what a user of the map gets) and, separately, drift-aligned (the terrain as mapped,
without the drift of the base estimate).
"""

from __future__ import annotations

import json

import pytest

from proprio_safe.cli import experiment as experiment_cli
from proprio_safe.experiments.contact_estimation import run_contact_experiment
from proprio_safe.experiments.state_estimation import run_state_experiment
from proprio_safe.experiments.terrain_estimation import run_terrain_experiment


@pytest.fixture(scope="module")
def terrain():
    return run_terrain_experiment(seed=0, resolutions=(0.2, 0.1, 0.05))


@pytest.fixture(scope="module")
def state():
    return run_state_experiment(seeds=range(10))


@pytest.fixture(scope="module")
def contact():
    return run_contact_experiment(seed=0)


def _fused(terrain, res="0.05"):
    return terrain["methods"]["fusion"][res]


# ---- terrain (Sec. V-A) -----------------------------------------------------------------------
def test_terrain_walk_crosses_both_slopes_and_the_platform_without_falling(terrain):
    assert not terrain["fell"]
    for name in ("slope1", "platform", "slope2"):
        seg = terrain["segments"][name]
        assert seg is not None and seg["ticks"][1] - seg["ticks"][0] > 500, name
    assert terrain["segments"]["slope1"]["slope_deg"] == pytest.approx(10.0, abs=1e-6)
    assert terrain["segments"]["slope2"]["slope_deg"] == pytest.approx(15.0, abs=1e-6)


def test_fused_support_plane_angle_error_is_at_most_half_a_degree_on_each_slope(terrain):
    err = _fused(terrain)["plane_error_deg"]
    assert err["slope1"] <= 0.5
    assert err["slope2"] <= 0.5


def test_fused_platform_height_error_is_at_most_one_centimetre_in_the_world_frame(terrain):
    v = _fused(terrain)
    assert v["platform"]["map_cells"] > 0
    assert abs(v["platform"]["plane_height_error_cm"]) <= 1.0
    assert abs(v["platform"]["map_height_error_cm"]) <= 1.0


def test_fused_map_has_no_trench_between_the_foot_tracks_in_the_world_frame(terrain):
    band = _fused(terrain)["map"]["between_tracks"]
    assert band["known_fraction"] >= 0.9
    assert band["mae_m"] <= 0.01


def test_fused_map_rmse_along_the_path_is_at_most_two_centimetres_in_the_world_frame(terrain):
    path = _fused(terrain)["map"]["path"]
    assert path["known_fraction"] >= 0.9
    assert path["rmse_m"] <= 0.02


def test_fused_map_stays_within_targets_once_the_base_drift_is_removed(terrain):
    v = _fused(terrain)
    assert abs(v["platform"]["plane_height_error_cm_aligned"]) <= 1.0
    assert v["map"]["between_tracks"]["mae_m_aligned"] <= 0.01
    assert v["map"]["path"]["rmse_m_aligned"] <= 0.02


def test_terrain_acceptance_block_passes_every_target(terrain):
    failed = [k for k, a in terrain["acceptance"].items() if not a["passed"]]
    assert not failed, failed


def test_point_updating_leaves_the_band_between_the_foot_tracks_unknown_or_worse(terrain):
    fused = _fused(terrain)["map"]["between_tracks"]
    point = terrain["methods"]["point"]["0.05"]["map"]["between_tracks"]
    assert point["known_fraction"] < 0.5 or point["mae_m_aligned"] > fused["mae_m_aligned"]


# ---- state (Sec. V-C) -------------------------------------------------------------------------
def test_state_runs_cross_the_slope_switches_without_falling(state):
    assert not state["any_fell"]
    assert len(state["runs"]) == 10
    assert all(r["distance_m"] > 9.4 for r in state["runs"])


def test_coupled_estimation_reduces_the_base_height_mae_by_at_least_half(state):
    assert state["mae_reduction_pct"] >= 50.0
    assert all(r["coupled"]["z_mae_m"] < r["decoupled"]["z_mae_m"] for r in state["runs"])


def test_coupled_estimation_reduces_the_base_height_error_variance_by_at_least_40_percent(state):
    assert state["variance_measure_for_acceptance"] == "pooled_var"
    assert state["variance_reduction_pct"]["pooled_var"] >= 40.0


# ---- contact (Sec. V-B) -----------------------------------------------------------------------
def test_pseudo_contacts_were_injected_during_true_stance(contact):
    assert contact["pseudo_contact_s"] >= 0.1 * contact["true_stance_s"]


def test_terrain_informed_contact_recovers_90_percent_of_true_stance(contact):
    v = contact["variants"]["terrain-informed"]
    assert v["stance_recall"] >= 0.9
    assert v["pseudo_contact_recall"] >= 0.9


def test_force_only_contact_misses_the_pseudo_contacts(contact):
    v = contact["variants"]["force-only"]
    assert v["pseudo_contact_recall"] < 0.5
    assert v["stance_recall"] < contact["variants"]["terrain-informed"]["stance_recall"]


def test_force_only_replay_agrees_with_the_table_ii_sigmoid_reference(contact):
    # The replay subtracts the foot-force offsets it learns in the air (noise level with ideal
    # sensors); the reference takes the raw readings, so a reading within that noise of F_mid
    # may flip (1 leg-tick in 30000 measured).
    assert contact["force_only_reference_agreement"] >= 0.9995


# ---- command line -----------------------------------------------------------------------------
def test_experiment_command_runs_a_short_contact_experiment_and_writes_json(tmp_path):
    import argparse

    parser = argparse.ArgumentParser()
    experiment_cli.register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["experiment", "contact", "--seconds", "1.5", "--out",
                              str(tmp_path)])
    code = args.func(args)
    data = json.loads((tmp_path / "contact.json").read_text())
    assert data["experiment"] == "contact"
    assert (tmp_path / "contact.png").is_file()
    assert code == (0 if data["acceptance"]["terrain_informed_stance_recall"]["passed"] else 1)


def test_experiment_command_rejects_a_non_positive_seed_count():
    import argparse

    parser = argparse.ArgumentParser()
    experiment_cli.register(parser.add_subparsers(dest="command"))
    with pytest.raises(SystemExit):
        parser.parse_args(["experiment", "state", "--seeds", "0"])
