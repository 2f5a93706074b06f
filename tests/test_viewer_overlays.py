"""The viewer's window-free parts: keys and scripts, overlay geoms, HUD text."""

from __future__ import annotations

import math

import numpy as np
import pytest

from proprio_safe.controller import Command
from proprio_safe.viewer import keys as kb
from proprio_safe.viewer.hud import LoopFigures, help_text, hud_lines
from proprio_safe.viewer.overlays import (
    HAZARD_RGBA,
    MAX_CELLS,
    all_geoms,
    hazard_geoms,
    height_colour,
    map_geoms,
    plane_geoms,
)


def _status(**changes):
    st = {
        "base_position": [0.0, 0.0, 0.28],
        "estimate_position": [0.0, 0.0, 0.28],
        "estimate_velocity": [0.3, 0.0, 0.0],
        "plane_normal": [0.0, 0.0, 1.0],
        "plane_d": 0.0,
        "rpy": [0.0, 0.0, 0.0],
        "hazard": None,
        "contact_estimate": [True, False, False, True],
        "forces": [[0, 0, 60.0], [0, 0, 0], [0, 0, 0], [0, 0, 60.0]],
        "last_solve_time_s": 0.002,
        "last_mpc_status": "solved",
        "qp_relaxed_count": 3,
    }
    st.update(changes)
    return st


def test_arrow_keys_step_velocity_and_leave_stand_for_trot():
    t = kb.Teleop()
    for key in (kb.KEY_UP, kb.KEY_UP, kb.KEY_UP, kb.KEY_LEFT, kb.KEY_PAGE_DOWN):
        t = kb.apply_key(t, key)
    assert (t.command.vx, t.command.vy, t.command.yaw_rate) == (0.3, 0.1, -0.2)
    assert t.command.gait == "trot"
    t = kb.apply_key(t, kb.KEY_1 + 3)  # 4: pace
    assert t.command.gait == "pace" and t.command.vx == 0.3
    t = kb.apply_key(t, kb.KEY_ENTER)
    assert (t.command.vx, t.command.gait) == (0.0, "stand")


def test_velocity_keys_saturate_at_the_teleop_limits():
    t = kb.Teleop()
    for _ in range(30):
        t = kb.apply_key(t, kb.KEY_UP)
    assert t.command.vx == kb.VX_MAX
    t.command.validate()


def test_space_pauses_b_toggles_cbf_backspace_requests_reset_and_other_keys_do_nothing():
    t = kb.apply_key(kb.Teleop(), kb.KEY_SPACE)
    assert t.paused and not kb.apply_key(t, kb.KEY_SPACE).paused
    b = kb.apply_key(kb.Teleop(), kb.KEY_B)
    assert (b.cbf, b.cbf_changed) == (False, True)
    assert kb.apply_key(kb.Teleop(), kb.KEY_BACKSPACE).reset_requested
    assert kb.apply_key(kb.Teleop(), 90) == kb.Teleop()


def test_gait_key_reverts_the_viewer_geom_group_toggle():
    assert kb.undo_viewer_toggle(kb.KEY_1 + 1, [1, 1, 0, 0, 0, 0]) == [1, 1, 1, 0, 0, 0]
    assert kb.undo_viewer_toggle(kb.KEY_UP, [1, 1, 0, 0, 0, 0]) is None


def test_script_is_parsed_sorted_and_bad_lines_name_the_line():
    keys = kb.parse_script("1.5 up  # faster\n\n0.5 2\n")
    assert [(k.t, k.key) for k in keys] == [(0.5, kb.KEY_1 + 1), (1.5, kb.KEY_UP)]
    with pytest.raises(ValueError, match="s.txt:2: key 'jump'"):
        kb.parse_script("1 up\n2 jump\n", source="s.txt")
    with pytest.raises(ValueError, match="time >= 0"):
        kb.parse_script("-1 up\n")


def _map(heights):
    h = np.asarray(heights, dtype=float)
    return {"heights": h, "known": np.isfinite(h), "x0": 0.0, "y0": 0.0, "resolution": 0.1}


def test_map_tiles_skip_unknown_cells_sit_at_cell_centres_and_colour_by_height():
    geoms = map_geoms(_map([[0.0, np.nan], [0.5, 1.0]]))
    assert len(geoms) == 3
    pos = sorted((round(g.pos[0], 3), round(g.pos[1], 3)) for g in geoms)
    assert pos == [(0.05, 0.05), (0.05, 0.15), (0.15, 0.15)]
    by_height = {round(g.pos[2] - 0.01, 3): g.rgba[:3] for g in geoms}
    assert by_height[0.0] == pytest.approx(height_colour(0.0))
    assert by_height[1.0] == pytest.approx(height_colour(1.0))
    assert by_height[0.0] != by_height[1.0]


def test_cells_beyond_h_thr_from_the_plane_under_the_robot_are_hazards():
    geoms = map_geoms(_map([[0.0, -0.8]]), _status(), h_thr=0.5)
    labels = {round(g.pos[0], 2): (g.label, g.rgba) for g in geoms}
    assert labels[0.05][0] == "map"
    assert labels[0.15] == ("hazard_cell", HAZARD_RGBA)


def test_large_maps_are_decimated_to_at_most_max_cells():
    geoms = map_geoms(_map(np.zeros((160, 160))))
    assert 0 < len(geoms) <= MAX_CELLS


def test_cbf_boundary_line_lies_gamma_before_s_prime_across_the_commanded_direction():
    hz = {"s": [1.2, 0.0, -0.8], "s_prime": [0.9, 0.0, 0.0], "distance": 1.2}
    geoms = hazard_geoms(_status(hazard=hz, rpy=[0.0, 0.0, math.pi / 2]),
                         Command(vx=0.0, vy=-0.4), gamma=0.15)
    line = next(g for g in geoms if g.label == "cbf_boundary")
    # heading +y, lateral -0.4 m/s: commanded direction +x in the world
    a, b = np.array(line.pos), np.array(line.to)
    assert 0.5 * (a + b)[:2] == pytest.approx([0.75, 0.0])
    assert (b - a)[0] == pytest.approx(0.0, abs=1e-9)
    assert {g.label for g in geoms} == {"hazard_s", "hazard_s_prime", "cbf_boundary"}
    assert hazard_geoms(_status(), Command()) == []


def test_plane_patch_is_under_the_base_on_the_plane():
    st = _status(plane_normal=[0.0, 0.0, 1.0], plane_d=-0.2)
    (patch,) = plane_geoms(st)
    assert patch.pos[2] == pytest.approx(0.205)


def test_all_geoms_has_feet_forces_and_trunk_estimate():
    q = np.tile([0.0, 0.8, -1.6], 4)
    geoms = all_geoms(_status(), _map([[0.0]]), Command(), q, true_pos=[0.0, 0.0, 0.27])
    labels = [g.label for g in geoms]
    assert labels.count("contact") == 4 and labels.count("force") == 2
    assert {"map", "plane", "trunk_estimate", "trunk_error"} <= set(labels)
    feet_z = [g.pos[2] for g in geoms if g.label == "contact"]
    assert all(z < 0.1 for z in feet_z)  # feet below the trunk, near the ground


def test_hud_shows_command_gait_solve_time_relaxations_and_hazard_distance():
    st = _status(hazard={"s": [1, 0, 0], "s_prime": [0.8, 0, 0], "distance": 0.92})
    rows = dict(hud_lines(Command(vx=0.3, gait="trot"), st,
                          LoopFigures(2.0, 0.9, 1.0, False, True, False, "estimate")))
    assert "+0.30" in rows["command"]
    assert rows["gait"].startswith("trot")
    assert rows["MPC solve"].startswith("2.00 ms")
    assert rows["relaxed solves"] == "3"
    assert rows["hazard"] == "0.92 m ahead"
    keys, actions = help_text()
    assert "Backspace" in keys and "reset" in actions
