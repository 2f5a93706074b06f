"""Long walks over their own tracks (issue 11): one 60 s figure of eight on unstructured ground,
recorded once and scored several ways, plus the revisit tracker on synthetic map snapshots and
the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from proprio_safe.cli import main
from proprio_safe.experiments.map_revisits import RevisitTracker
from proprio_safe.experiments.revisit import (
    TARGET_RSS_GROWTH_MB,
    TARGET_SELF_CONSISTENCY_M,
    eight_period_s,
    figure_eight_route,
    score_memory,
    score_revisit_walk,
    walk_revisits,
)

RES = 0.05


def _snapshot(heights: np.ndarray, x0: float = 0.0, y0: float = 0.0,
              conf: float = 50.0) -> dict:
    known = np.isfinite(heights)
    return {"heights": heights, "confidence": np.where(known, conf, 0.0), "known": known,
            "x0": x0, "y0": y0, "resolution": RES}


# ---- the tracker on synthetic snapshots ------------------------------------------------------
def test_a_cell_written_again_after_the_gap_is_scored_against_its_first_mapping():
    tr = RevisitTracker((0.0, 1.0, 0.0, 1.0), RES, min_gap_s=10.0, gap_bins_s=(10.0, 60.0))
    h = np.full((4, 4), np.nan)
    h[1, 2] = 0.10
    tr.add(_snapshot(h), 0.0, height_error=0.0)   # first confident write
    tr.add(_snapshot(h), 5.0, height_error=0.0)   # left alone
    h2 = h.copy()
    h2[1, 2] = 0.13
    tr.add(_snapshot(h2), 20.0, height_error=0.01)  # walked over again, 20 s later
    h3 = h2.copy()
    h3[1, 2] = 0.125
    tr.add(_snapshot(h3), 20.5, height_error=0.01)  # still under the feet
    tr.add(_snapshot(h3), 21.0, height_error=0.01)  # settled: the revisit ends
    s = tr.score(10.0)
    assert s["revisits"] == 1 and s["cells_mapped"] == 1 and s["cells_revisited"] == 1
    assert s["rmse_m"] == pytest.approx(0.025)
    assert s["rmse_m_aligned"] == pytest.approx(0.015)  # the trunk's 1 cm drift removed
    assert tr.score(60.0)["revisits"] == 0
    assert [row["revisits"] for row in tr.by_gap()] == [1, 0]


def test_writes_within_the_gap_are_one_pass_not_a_revisit():
    tr = RevisitTracker((0.0, 1.0, 0.0, 1.0), RES, min_gap_s=10.0, gap_bins_s=(10.0,))
    for k in range(40):  # a cell under the feet, rewritten every 0.5 s for 20 s
        h = np.full((4, 4), np.nan)
        h[0, 0] = 0.1 + 0.001 * k
        tr.add(_snapshot(h), 0.5 * k, height_error=0.0)
    assert tr.score()["revisits"] == 0 and tr.score()["cells_mapped"] == 1


def test_low_confidence_is_not_a_first_mapping_and_cells_outside_are_counted():
    tr = RevisitTracker((0.0, 0.1, 0.0, 0.1), RES)  # 2 x 2 cells
    h = np.full((4, 4), 0.2)
    tr.add(_snapshot(h, conf=1.0), 0.0, height_error=0.0)
    assert tr.score()["cells_mapped"] == 0
    assert tr.untracked_writes == 12
    tr.add(_snapshot(h), 1.0, height_error=0.0)
    assert tr.score()["cells_mapped"] == 4
    size = tr.nbytes()
    tr.add(_snapshot(h, x0=-0.1, y0=-0.1), 2.0, height_error=0.0)  # window partly outside
    assert tr.nbytes() == size


def test_figure_eight_route_alternates_full_left_and_right_circles():
    route = figure_eight_route(60.0)
    circles = route.segments[1:]
    assert route.duration >= 60.0
    assert all(s.duration == pytest.approx(eight_period_s() / 2) for s in circles)
    assert [math.copysign(1, s.command.yaw_rate) for s in circles[:4]] == [1, -1, 1, -1]
    # each circle turns a full 2 pi
    assert all(abs(s.command.yaw_rate) * s.duration == pytest.approx(2 * math.pi)
               for s in circles)


# ---- one 60 s walk, scored several ways -------------------------------------------------------
@pytest.fixture(scope="session")
def walk():
    return walk_revisits(60.0, seed=3)


def test_sixty_second_figure_eight_does_not_fall_and_finds_no_false_hazard(walk):
    r = score_revisit_walk(walk)
    assert not r["fell"], f"fell at {r['fell_at_s']} s"
    fh = r["false_hazards"]
    assert not fh["scene_has_hazards"]
    assert (fh["hazard_samples"], fh["cbf_active_solves"], fh["max_drop_cells"]) == (0, 0, 0)
    # the 10-minute experiment's own checks (its memory check starts after the first minute,
    # past this walk's end: the memory test below scores it after the first lap)
    acc = r["acceptance"]
    assert all(acc[k]["passed"] for k in ("no_fall", "no_false_hazard",
                                          "self_consistency_rmse_m")), acc


def test_revisited_cells_agree_with_their_first_mapping_within_two_cm(walk):
    for gap in (10.0, 30.0):
        c = score_revisit_walk(walk, min_gap_s=gap)["self_consistency"]
        assert c["revisits"] > 500, c
        assert c["rmse_m"] <= TARGET_SELF_CONSISTENCY_M, c
        assert c["rmse_m_aligned"] <= TARGET_SELF_CONSISTENCY_M, c


def test_most_mapped_cells_are_walked_over_again_on_the_second_lap(walk):
    c = score_revisit_walk(walk)["self_consistency"]
    assert c["cells_mapped"] > 800
    assert c["revisited_fraction"] >= 0.8, c


def test_map_matches_the_terrain_and_odometry_drifts_little(walk):
    r = score_revisit_walk(walk)
    path = r["map"]["path"]
    assert path["rmse_m_aligned"] <= 0.03, path
    assert path["known_fraction"] >= 0.7, path
    d = r["drift"]
    assert d["distance_m"] > 20.0
    assert d["horizontal_error_pct_of_distance"] <= 2.0, d


def test_memory_and_map_sizes_do_not_grow_after_the_first_lap(walk):
    first_lap = eight_period_s() + 3.0
    m = score_memory(walk, after_s=first_lap)
    assert m["samples"] >= 12
    assert m["window_cells"]["max_rise"] == 0
    # after the first lap the eight is mapped: the area archived hardly grows
    assert m["archive_cells"]["max_rise"] <= 0.05 * m["archive_cells"]["last"], m
    if math.isfinite(m["rss_mb"]["max_rise"]):  # Linux /proc
        assert m["rss_mb"]["max_rise"] <= TARGET_RSS_GROWTH_MB, m


# ---- the command ------------------------------------------------------------------------------
def test_revisit_command_writes_its_json_and_table(tmp_path, capsys):
    code = main(["experiment", "revisit", "--seconds", "3", "--sensors", "realistic",
                 "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert "self-consistency" in out and "false hazards" in out
    data = json.loads((tmp_path / "revisit.json").read_text())
    assert data["sensors"] == "realistic" and not data["fell"]
    assert set(data["acceptance"]) == {"no_fall", "no_false_hazard", "self_consistency_rmse_m",
                                       "rss_growth_mb"}
    # 3 s cannot revisit anything: no self-consistency figure, so the command reports a failure
    assert data["self_consistency"]["revisits"] == 0 and code == 1


def test_revisit_command_rejects_an_unknown_sensor_preset(capsys):
    assert main(["experiment", "revisit", "--sensors", "perfect"]) == 2
    assert "perfect" in capsys.readouterr().err
