"""The ``experiment sensors`` report: every model x sensors x scenario walk, scored, on a tiny
duration (the figures of the full report are in docs/revisit.md)."""

from __future__ import annotations

import dataclasses
import json
import math

from proprio_safe.cli import main
from proprio_safe.experiments import sensors_report
from proprio_safe.experiments.acceptance import LOCOMOTION_WALKS
from proprio_safe.experiments.sensors_report import (
    FOREIGN_BUILTIN_LABEL,
    LOCOMOTION_SCENARIOS,
    MODELS,
    SCENARIOS,
    format_table,
    run_sensors_report,
)
from proprio_safe.sim import SENSOR_PRESETS, SensorConfig
from proprio_safe.sim.foreign_model import write_menagerie_like_mjcf
from test_locomotion import FLAT_COMMANDS


def test_sensors_command_runs_every_model_sensor_and_scenario_walk(tmp_path, capsys):
    code = main(["experiment", "sensors", "--seconds", "0.3", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    data = json.loads((tmp_path / "sensors.json").read_text())
    combos = {(r["model"], r["sensors"], r["scenario"]) for r in data["rows"]}
    assert combos == {(m, s, sc.name) for m in MODELS for s in SENSOR_PRESETS for sc in SCENARIOS}
    assert data["foreign_model"] == FOREIGN_BUILTIN_LABEL
    for r in data["rows"]:
        assert not r["fell"] and r["seconds"] > 0.29
        assert 0 <= r["height_mae_m"] < 0.1  # the estimate starts on the true trunk
        assert "stale_imu_samples" in r["counters"]
    # 0.3 s is inside the 2 s settle: no trunk height is scored, so its checks fail
    assert code == 1 and "checks passed" in out


def test_foreign_model_path_and_jobs_run_the_same_walks(tmp_path):
    path = write_menagerie_like_mjcf(tmp_path / "go1.xml")
    kwargs = {"seconds": 0.2, "models": ("foreign",), "sensors": ("realistic",),
              "scenarios": SCENARIOS[:1]}
    serial = run_sensors_report(foreign_model=path, **kwargs)
    parallel = run_sensors_report(foreign_model=str(path), jobs=2, **kwargs)
    assert serial["foreign_model"] == str(path)
    a, b = serial["rows"][0], parallel["rows"][0]
    # a run is a function of its seed: the same walk in another process
    assert a["height_mae_m"] == b["height_mae_m"] and a["counters"] == b["counters"]


def test_locomotion_walks_are_those_of_the_locomotion_tests_and_scored_for_the_fall_only(
        tmp_path):
    flat = {(sc.vx, sc.vy, sc.yaw_rate) for sc in LOCOMOTION_SCENARIOS if sc.scene == "flat"}
    assert flat == set(FLAT_COMMANDS.values())
    # issue 3's walks with their seeds, but the foreign-model one (both models walk them all)
    walks = [c for c in LOCOMOTION_WALKS if not c.foreign]
    assert [(sc.scene, (sc.vx, sc.vy, sc.yaw_rate), sc.seconds, sc.seed)
            for sc in LOCOMOTION_SCENARIOS] == [(c.scene, c.command, c.seconds, c.seed)
                                                for c in walks]
    assert {sc.scene for sc in LOCOMOTION_SCENARIOS} == {
        "flat", "ramp10", "ramp15", "ramp20", "paper_slopes", "unstructured"}
    code = main(["experiment", "sensors", "--walks", "locomotion", "--models", "foreign",
                 "--seconds", "0.2", "--out", str(tmp_path)])
    data = json.loads((tmp_path / "sensors.json").read_text())
    assert data["walks"] == "locomotion"
    assert {(r["model"], r["sensors"]) for r in data["rows"]} == {("foreign", "realistic")}
    assert [r["seed"] for r in data["rows"]] == [sc.seed for sc in LOCOMOTION_SCENARIOS]
    assert len(data["rows"]) == len(LOCOMOTION_SCENARIOS)
    # no estimation bound on these walks: 0.2 s without a fall passes
    assert all(set(r["acceptance"]) == {"completed", "no_fall"} for r in data["rows"])
    assert code == 0


def test_a_walk_the_controller_refuses_is_a_failed_row_and_the_report_goes_on(monkeypatch):
    # every foot reading beyond the estimator's plausibility limit (1e4 units): the first
    # controller step raises an InputError
    refused = dataclasses.replace(SensorConfig(), foot_force_offset=2e4)
    monkeypatch.setattr(sensors_report, "sensor_preset", lambda _name: refused)
    results = run_sensors_report(seconds=0.2, models=("own",), sensors=("ideal",),
                                 scenarios=SCENARIOS[:2])
    assert len(results["rows"]) == 2
    for r in results["rows"]:
        assert "foot_force" in r["error"] and not r["fell"]
        assert not r["acceptance"]["completed"]["passed"]
        assert math.isnan(r["height_mae_m"])
    table = format_table(results)
    assert "abort" in table and "aborted: own ideal flat_0.5" in table


def test_sensors_command_rejects_a_missing_foreign_model(tmp_path, capsys):
    assert main(["experiment", "sensors", "--foreign-model", str(tmp_path / "none.xml")]) == 2
    assert "none.xml" in capsys.readouterr().err


def test_contact_experiment_takes_the_realistic_sensors(tmp_path, capsys):
    main(["experiment", "contact", "--seconds", "1", "--sensors", "realistic",
          "--out", str(tmp_path)])
    data = json.loads((tmp_path / "contact.json").read_text())
    assert data["sensors"] == "realistic" and not data["fell"]
    # the pseudo-contact model of the experiment is kept under the faults
    assert data["pseudo_contact_settings"]["prob"] > 0
    assert main(["experiment", "contact", "--sensors", "noisy"]) == 2
    assert "noisy" in capsys.readouterr().err
