"""The campaign's ``sensors`` axis: presets and fault overrides per row, checked before anything
runs, and handed to the walk."""

from __future__ import annotations

import pytest

from proprio_safe.campaign.inputs import sensors_of
from proprio_safe.campaign.runs import run_row
from proprio_safe.campaign.spec import SpecError, expand, parse_spec
from proprio_safe.sim import SensorConfig


def test_sensors_axis_expands_to_one_row_per_preset_with_its_faults():
    spec = parse_spec({"campaign": {"seconds": 1.0},
                       "axes": {"sensors": ["ideal", "realistic"], "seed": [0, 1]}})
    rows = expand(spec)
    assert [(r.params["sensors"], r.params["seed"]) for r in rows] == [
        ("ideal", 0), ("ideal", 1), ("realistic", 0), ("realistic", 1)]
    configs = [sensors_of(r.params, r.context) for r in rows]
    assert configs[0] == SensorConfig() and not configs[0].faults.active
    assert configs[2] == SensorConfig.realistic() and configs[2].faults.active


def test_fault_field_axis_overrides_the_preset_and_leaves_the_other_faults():
    spec = parse_spec({"campaign": {"seconds": 1.0},
                       "fixed": {"sensors": "realistic"},
                       "axes": {"sensors.imu_stale_prob": [0.0, 0.05]}})
    faults = [sensors_of(r.params, r.context).faults for r in expand(spec)]
    assert [f.imu_stale_prob for f in faults] == [0.0, 0.05]
    realistic = SensorConfig.realistic().faults
    assert all(f.lost_state_prob == realistic.lost_state_prob for f in faults)
    # without a preset the overrides apply over ideal
    spec = parse_spec({"campaign": {"seconds": 1.0},
                       "axes": {"sensors.lost_state_prob": [0.01]}})
    (only,) = [sensors_of(r.params, r.context).faults for r in expand(spec)]
    assert only.lost_state_prob == 0.01 and only.foot_force_offset_std == 0.0


@pytest.mark.parametrize("data, key", [
    ({"axes": {"sensors": ["ideal", "noisy"]}}, "axes.sensors"),
    ({"axes": {"sensors": [1, 2]}}, "axes.sensors"),
    ({"axes": {"sensors.imu_stale_prob": [0.5, 2.0]}}, "axes.sensors.imu_stale_prob"),
    ({"axes": {"sensors.imu_stale_max_run": [2.5]}}, "axes.sensors.imu_stale_max_run"),
    ({"axes": {"sensors.gyro_drift": [0.1]}}, "axes.sensors.gyro_drift"),
    ({"campaign": {"experiment": "cliff"}, "axes": {"sensors": ["ideal"]}}, "axes.sensors"),
])
def test_bad_sensor_axes_stop_the_spec_naming_the_key(data, key):
    with pytest.raises(SpecError) as e:
        expand(parse_spec({"campaign": {"seconds": 1.0}, **data}, source="bad.toml"))
    assert key in str(e.value) and "bad.toml" in str(e.value)


def test_a_realistic_row_walks_with_the_faulty_sensors():
    """Same seed, same 1.5 s walk: only the sensors differ, so the estimate differs."""
    spec = parse_spec({"campaign": {"seconds": 1.5},
                       "fixed": {"command.vx": 0.3},
                       "axes": {"sensors": ["ideal", "realistic"]}})
    ideal, realistic = (run_row(r) for r in expand(spec))
    assert ideal["status"] == realistic["status"] == "ok", (ideal["error"], realistic["error"])
    assert ideal["sensors"] == "ideal" and realistic["sensors"] == "realistic"
    assert not ideal["fell"] and not realistic["fell"]
    assert ideal["est_pos_mae_x_m"] != realistic["est_pos_mae_x_m"]
