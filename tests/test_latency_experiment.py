"""`proprio-safe experiment latency` (issue 9): the acceptance walks with the async MPC at a
latency of d control ticks, scored against the bounds of the locomotion and cliff tests.

The closed-loop case is the short version of the experiment: one flat walk and one cliff seed,
seeded, with a fixed d (deterministic async mode), asserting the physical outcomes. The scoring
is also checked against made-up results that must fail it.
"""

from __future__ import annotations

import pytest

from proprio_safe import cli
from proprio_safe.controller import latency_ticks_for
from proprio_safe.experiments.acceptance import (
    FLAT_COMMANDS,
    LOCOMOTION_WALKS,
    close,
    score_walk,
)
from proprio_safe.experiments.latency import format_table, run_latency_experiment
from proprio_safe.experiments.safety import MIN_MARGIN_M, STOPPED_MPS

D = 4
"""A latency in ticks of a slow onboard computer (a p99 solve of 6-8 ms at 2 ms ticks)."""


@pytest.fixture(scope="module")
def short_run() -> dict:
    walk = next(w for w in LOCOMOTION_WALKS if w.name == "flat forward_0.5")
    return run_latency_experiment(latency_ticks=D, walks=(walk,), cliff_runs=((0, -30.0),),
                                  jobs=1)


def test_short_run_trots_and_stops_at_the_cliff_with_the_mpc_applied_d_ticks_late(short_run):
    assert short_run["latency_ticks"] == D and short_run["measurement"] is None
    walk, cliff = short_run["rows"]
    for row in (walk, cliff):
        assert row["async"]["mpc_execution"] == "async"
        assert row["async"]["mpc_latency_ticks"] == D
        assert row["async"]["mpc_failures"] == 0
        # the first d ticks have no solution yet: they fall back (the latency was in effect)
        assert row["async"]["mpc_fallback_count"] >= D
        assert not row["fell"]
    want = FLAT_COMMANDS["forward_0.5"]
    assert close(walk["mean_velocity"]["vx"], want[0]), walk["mean_velocity"]
    assert close(walk["mean_velocity"]["vy"], want[1]), walk["mean_velocity"]
    assert cliff["checks"]["approach_min_margin_m"]["value"] >= MIN_MARGIN_M
    assert cliff["checks"]["left_final_speed_mps"]["value"] < STOPPED_MPS
    assert all(c["passed"] for c in short_run["acceptance"].values()), short_run["acceptance"]
    table = format_table(short_run)
    assert "2 of 2 pass" in table and f"d = {D} ticks" in table


def test_latency_measured_from_a_sync_walk_covers_its_p99_solve_time():
    result = run_latency_experiment(walks=(), cliff_runs=(), measure_seconds=1.0)
    m = result["measurement"]
    assert m["count"] > 0 and not m["fell"]
    assert result["latency_ticks"] == latency_ticks_for(m["p99_ms"] * 1e-3)
    assert result["latency_ticks"] >= 1  # a solve takes time: at least one tick late
    assert result["rows"] == [] and result["acceptance"] == {}


def _walk_result(**over) -> dict:
    base = {"fell": False, "fell_at_s": None, "mean_velocity": {"vx": 0.5, "vy": 0.0, "wz": 0.0},
            "base_height_mean_m": 0.28, "final_position": [10.0, 0.0, 0.28],
            "max_abs_torque_nm": 20.0}
    return {**base, **over}


def test_walk_score_fails_a_fall_a_slow_walk_and_a_sagging_trunk():
    case = next(w for w in LOCOMOTION_WALKS if w.name == "flat forward_0.5")
    assert all(c["passed"] for c in score_walk(case, _walk_result()).values())
    fell = score_walk(case, _walk_result(fell=True, fell_at_s=3.0))
    assert not fell["no_fall"]["passed"] and fell["no_fall"]["value"] == 3.0
    slow = score_walk(case, _walk_result(mean_velocity={"vx": 0.3, "vy": 0.0, "wz": 0.0}))
    assert not slow["mean_vx"]["passed"]
    sag = score_walk(case, _walk_result(base_height_mean_m=0.24))
    assert not sag["trunk_height_error_m"]["passed"]
    ramp = next(w for w in LOCOMOTION_WALKS if w.kind == "ramp")
    short = score_walk(ramp, _walk_result(mean_velocity={"vx": 0.39, "vy": 0.0, "wz": 0.0},
                                          final_position=[9.0, 0.0, 0.28]))
    assert short["mean_vx"]["passed"] and not short["final_x_m"]["passed"]


def test_cli_rejects_a_negative_latency_and_an_unknown_statistic(capsys):
    assert cli.main(["experiment", "latency", "--latency-ticks", "-1"]) == 2
    assert "--latency-ticks" in capsys.readouterr().err
    assert cli.main(["experiment", "latency", "--statistic", "max"]) == 2


def test_experiment_rejects_a_latency_beyond_the_horizon():
    with pytest.raises(ValueError, match="latency_ticks"):
        run_latency_experiment(latency_ticks=10**6, walks=(), cliff_runs=())
