"""Stairs, blind: a short flight of 0.10 m steps climbed up and down at 0.3 m/s on the
controller's estimates (swing clearance over the map, steps found by early touchdowns,
footholds off the mapped edges): up with the default safety (both CBFs, the probe for missing
ground), down with the CBFs off (the controller's own capability) and with the default safety
(the feet probe each tread blind: docs/stairs.md).

Each walk runs once per session (about 10 s simulated each) and is scored several ways."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from proprio_safe.config import ControllerConfig
from proprio_safe.experiments.stairs import (
    APPROACH_M,
    format_table,
    run_stairs,
    stairs_scene,
    stairs_table,
)

#: Steps of the test flight (the acceptance runs in docs/stairs.md use 8).
STEPS = 4
SEED = 3


@pytest.fixture(scope="session")
def walks() -> dict[str, dict[str, Any]]:
    return {d: run_stairs(d, 0.10, SEED, steps=STEPS, cbf=d == "up") for d in ("up", "down")}


@pytest.mark.parametrize("direction", ["up", "down"])
def test_stairs_are_crossed_without_a_fall(walks: dict[str, dict[str, Any]],
                                           direction: str) -> None:
    r = walks[direction]
    assert not r["fell"], r
    assert r["reached"], r


def test_climbing_finds_the_steps_by_touch_and_raises_the_swings(
        walks: dict[str, dict[str, Any]]) -> None:
    up = walks["up"]
    # The front feet meet each step blind: their early touchdowns write it into the map ...
    assert up["step_touchdowns"] >= STEPS, up
    # ... and the swings behind them are raised over it.
    assert up["swing_raises"] >= STEPS, up


@pytest.mark.parametrize("direction", ["up", "down"])
def test_the_estimator_finds_the_ground_under_the_feet_is_not_one_plane_on_the_steps(
        walks: dict[str, dict[str, Any]], direction: str) -> None:
    # Feet on a lower tread stand more than the gate below the support plane across the
    # risers, so their foot-height rows are weakened (estimator::plane_misfit).
    r = walks[direction]
    assert r["plane_misfit_ticks"] > 0, r


@pytest.mark.parametrize("direction", ["up", "down"])
def test_swing_feet_rarely_strike_the_stairs(walks: dict[str, dict[str, Any]],
                                             direction: str) -> None:
    # Fewer scuffs than steps per foot pair: most swings pass the noses without a touch.
    r = walks[direction]
    assert r["scuffs"] <= 2 * STEPS, r


def test_the_stair_scene_is_parameterised_by_its_rise() -> None:
    for rise in (0.10, 0.15):
        up = stairs_scene(rise, "up", steps=STEPS)
        down = stairs_scene(rise, "down", steps=STEPS)
        x = APPROACH_M + 0.15 + 0.30 * np.arange(STEPS - 1)
        np.testing.assert_allclose(up.height_at(x, 0 * x), rise * np.arange(1, STEPS))
        np.testing.assert_allclose(down.height_at(x, 0 * x), rise * np.arange(STEPS - 1, 0, -1))
        assert up.height_at(0.0, 0.0) == 0.0
        assert down.height_at(0.0, 0.0) == pytest.approx(STEPS * rise)
    with pytest.raises(ValueError, match="rise_m"):
        stairs_scene(0.0, "up")
    with pytest.raises(ValueError, match="direction"):
        stairs_scene(0.1, "sideways")


def test_the_table_counts_falls_and_scuffs_per_rise_and_direction() -> None:
    runs = [{"rise_m": 0.1, "direction": "up", "seed": s, "fell": s == 2, "reached": s != 2,
             "scuffs": s} for s in (1, 2, 3)]
    (row,) = stairs_table(runs)
    assert (row["fell"], row["reached"], row["max_scuffs"], row["seeds"]) == (1, 2, 3, [1, 2, 3])


def test_the_experiment_table_names_each_row_and_check() -> None:
    runs = [{"rise_m": 0.1, "direction": d, "seed": 1, "fell": d == "down", "reached": d == "up",
             "scuffs": 2, "ground_misses": 3} for d in ("up", "down")]
    text = format_table({"cbf": True, "table": stairs_table(runs), "acceptance": {
        "no_fall_0.10": {"value": 1, "target": 0, "op": "==", "passed": False}}})
    assert "CBFs on" in text and "no_fall_0.10: 1 (target == 0) FAILED" in text
    assert [ln.split()[1] for ln in text.splitlines()[2:4]] == ["down", "up"]


def test_the_clearance_margin_is_a_configuration_key() -> None:
    cfg = ControllerConfig()
    assert cfg.swing.clearance == 0.0  # off by default; run_stairs uses STAIRS_CLEARANCE_M
    with pytest.raises(ValueError, match="swing.clearance"):
        cfg.replace(swing=cfg.swing.__class__(clearance=0.5)).validate()


def test_the_descent_with_the_default_safety_probes_the_treads_and_walks_down() -> None:
    r = run_stairs("down", 0.10, SEED, steps=STEPS, cbf=True)
    assert not r["fell"], r
    assert r["reached"], r
    # The first step down is found by a probe and written; the treads after it are probed as a
    # flight (found loaded, not written), and none is taken for a drop.
    assert r["ground_probes"] >= 2, r
    assert r["steps_down_found"] == 1, r
    assert r["ground_misses"] == 0, r
