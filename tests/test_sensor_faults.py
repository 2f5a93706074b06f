"""Go1 sensor faults of the simulator (proprio_safe.sim.faults) and the estimator's handling:
each fault alone is detected or counted (or compensated) while the robot keeps walking, and all
of them together (the ``realistic`` preset) leave the walk and its estimates within 1.5x of the
ideal sensors'."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import pytest

from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command, Controller
from proprio_safe.errors import ConfigError
from proprio_safe.experiments.walk import run_walk
from proprio_safe.route import Route, Segment
from proprio_safe.sim import Go1Sim, SensorConfig, sensor_preset
from proprio_safe.sim.faults import SensorFaults
from proprio_safe.sim.scene import load_scene

STAND = Command(gait="stand")
TROT = Command(vx=0.5)


def _walk(faults: SensorFaults, seconds: float = 2.0,
          phases: Sequence[tuple[Command, float]] | None = None,
          after_phase: list[Any] | None = None):
    """A seeded walk on flat ground (``phases``: (command, s) in turn; default a trot at
    0.5 m/s for ``seconds``); the controller status after each phase goes to ``after_phase``."""
    sim = Go1Sim(load_scene("flat"), seed=3, sensors=SensorConfig(faults=faults))
    state = sim.reset()
    ctl = Controller(ControllerConfig())
    ctl.reset(state, position=sim.truth().base_pos)
    states = []
    for cmd, secs in phases or ((TROT, seconds),):
        for _ in range(int(round(secs / sim.control_dt))):
            state = sim.step(ctl.step(state, cmd))
            states.append(state)
        if after_phase is not None:
            after_phase.append(ctl.status())
    return sim, ctl, states


def test_faults_are_off_by_default_and_on_in_the_realistic_preset():
    assert not SensorFaults().active
    assert not SensorConfig().faults.active
    assert SensorConfig.realistic().faults.active


def test_fault_config_loads_from_toml_with_preset_and_override(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('[faults]\npreset = "realistic"\nlost_state_prob = 0.0\n')
    f = SensorFaults.from_toml(p)
    assert f.lost_state_prob == 0.0
    assert f.imu_stale_prob == SensorFaults.realistic().imu_stale_prob
    with pytest.raises(ConfigError, match="unknown keys.*imu_stale"):
        SensorFaults.from_dict({"imu_stale": 0.1})
    with pytest.raises(ConfigError, match="imu_stale_prob: 2.0"):
        SensorFaults(imu_stale_prob=2.0)
    with pytest.raises(ConfigError, match="imu_stale_max_run"):
        SensorFaults(imu_stale_max_run=0)
    with pytest.raises(ConfigError, match="preset"):
        SensorFaults.from_dict({"preset": "broken"})
    p.write_text("[faults\n")
    with pytest.raises(ConfigError, match="s.toml: not valid TOML"):
        SensorFaults.from_toml(p)
    # the one TOML reader of the package (config.read_toml_file) names a missing file
    with pytest.raises(ConfigError, match="none.toml: no such sensor faults file"):
        SensorFaults.from_toml(tmp_path / "none.toml")
    with pytest.raises(ConfigError, match="none.toml: no such sensors file"):
        SensorConfig.from_toml(tmp_path / "none.toml")


def test_sensors_table_takes_a_preset_noise_overrides_and_fault_overrides(tmp_path):
    p = tmp_path / "walk.toml"
    p.write_text('[sensors]\npreset = "realistic"\ngyro_noise_std = 0.01\n'
                 '[sensors.faults]\nlost_state_prob = 0.0\n')
    c = SensorConfig.from_toml(p)
    assert c.gyro_noise_std == 0.01
    assert c.faults.lost_state_prob == 0.0
    assert c.faults.foot_force_offset_std == SensorFaults.realistic().foot_force_offset_std
    assert SensorConfig.from_dict({}) == sensor_preset("ideal")
    assert SensorConfig.from_dict({"preset": "realistic"}) == SensorConfig.realistic()
    with pytest.raises(ConfigError, match="unknown keys.*gyro_nois"):
        SensorConfig.from_dict({"gyro_nois": 0.1})
    with pytest.raises(ConfigError, match="SensorFaults.lost_state_prob"):
        SensorConfig.from_dict({"faults": {"lost_state_prob": 0.9}})
    with pytest.raises(ConfigError, match="expected one of ideal, realistic"):
        SensorConfig.from_dict({"preset": "noisy"})


def test_stale_imu_runs_are_detected_and_counted_and_the_robot_keeps_walking():
    sim, ctl, _ = _walk(SensorFaults(imu_stale_prob=0.02, imu_stale_max_run=10))
    injected = sim._sensors.faults.counts["imu_stale_ticks"]
    assert injected > 20
    assert ctl.status().stale_imu_samples == injected
    assert not sim.fell() and sim.truth().base_pos[0] > 0.6


def test_lost_lowstates_repeat_the_previous_state_and_the_robot_keeps_walking():
    sim, ctl, states = _walk(SensorFaults(lost_state_prob=0.02))
    lost = sim._sensors.faults.counts["lost_states"]
    repeats = sum(a is b for a, b in zip(states, states[1:]))
    assert lost > 5 and repeats == lost
    assert ctl.status().repeated_states == lost  # the core sees bit-identical LowStates
    assert ctl.status().stale_imu_samples >= lost  # a repeated state repeats its IMU
    assert not sim.fell() and sim.truth().base_pos[0] > 0.6


def test_encoder_quantisation_rounds_joint_angles_and_the_robot_keeps_walking():
    res = 1e-3
    sim, _, states = _walk(SensorFaults(encoder_resolution_rad=res), seconds=1.0)
    q = np.asarray(states[-1].q)
    assert np.allclose(q / res, np.round(q / res), atol=1e-6)
    assert not sim.fell() and sim.truth().base_pos[0] > 0.25


def test_foot_force_offsets_are_learnt_in_the_air_and_the_robot_keeps_walking():
    sim, ctl, _ = _walk(SensorFaults(foot_force_offset_std=20.0))
    off = sim._sensors.faults.force_offset
    assert np.ptp(off) > 5.0
    learnt = np.asarray(ctl.status().force_offsets)
    assert np.max(np.abs(learnt - off)) < 1.5, (learnt, off)
    assert not sim.fell() and sim.truth().base_pos[0] > 0.6


def test_foot_force_drift_is_followed_by_the_learnt_offsets_while_walking():
    sim, ctl, _ = _walk(SensorFaults(foot_force_drift_std=3.0), seconds=3.0)
    # A fast drift (6x the realistic one), so that it moves far in 3 s: the learnt offsets
    # follow it with the lag of their filter (0.3 s of air time).
    drift = sim._sensors.faults.force_drift
    assert np.mean(np.abs(drift)) > 3.0
    learnt = np.asarray(ctl.status().force_offsets)
    assert np.mean(np.abs(learnt - drift)) < 0.6 * np.mean(np.abs(drift)), (learnt, drift)
    assert not sim.fell() and sim.truth().base_pos[0] > 1.0


def test_stand_calibrates_offsets_then_gains_from_the_known_weight_and_the_robot_walks_on():
    faults = SensorFaults(foot_force_offset_std=20.0, foot_force_scale_std=0.1)
    statuses: list[Any] = []
    # Trotting in place between the stands: the feet come back under the hips, so the stand's
    # loads are near the four-way split (a stop from 0.5 m/s leaves 9 N on one rear foot).
    sim, ctl, _ = _walk(faults, phases=((STAND, 0.6), (Command(), 1.0), (STAND, 1.0)),
                        after_phase=statuses)
    inj = sim._sensors.faults
    st = statuses[0]
    # Before any swing: offsets from the stand with nominal gains, within the scale error of a
    # ~30 N load.
    assert st.force_calibrations >= 1 and st.force_gains == [1.0] * 4
    assert np.max(np.abs(np.asarray(st.force_offsets) - inj.force_offset)) < 8.0
    st = statuses[2]
    assert st.force_calibrations >= 2
    assert np.max(np.abs(np.asarray(st.force_gains) - inj.force_scale)) < 0.03, (
        st.force_gains, inj.force_scale)
    assert np.max(np.abs(np.asarray(st.force_offsets) - inj.force_offset)) < 1.5
    assert not sim.fell()


def test_imu_bias_random_walk_moves_the_biases_and_the_robot_keeps_walking():
    # 10x the realistic walk, so that it is large within the test's 2 s.
    sim, ctl, _ = _walk(SensorFaults(gyro_bias_walk_std=1e-3, accel_bias_walk_std=2e-2))
    inj = sim._sensors.faults
    assert np.max(np.abs(inj.gyro_bias_walk)) > 2e-4
    assert np.max(np.abs(inj.accel_bias_walk)) > 4e-3
    assert not sim.fell() and sim.truth().base_pos[0] > 0.6
    assert abs(ctl.status().estimate_position[0] - sim.truth().base_pos[0]) < 0.05


# All faults together: one seeded walk per preset, shared by the tests below. A 0.6 s stand
# (the stand calibration), then 5 s at 0.5 m/s on flat ground.
_PRESET_ROUTE = Route((Segment(0.6, STAND), Segment(5.0, TROT)))


def _preset_walk(name: str) -> dict[str, Any]:
    seen: dict[str, Any] = {"xy": []}

    def after_ticks(sim: Any, ctl: Any) -> None:
        seen["xy"].append(np.array(sim.truth().base_pos[:2]))
        seen["estimate"] = np.array(ctl.status().estimate_position[:2])
        seen["status"] = ctl.status()

    result = run_walk("flat", route=_PRESET_ROUTE, seconds=_PRESET_ROUTE.duration, seed=6,
                      sensors=sensor_preset(name), frame_callback=after_ticks, frame_every=25)
    xy = np.asarray(seen["xy"])
    result["distance_m"] = float(np.sum(np.linalg.norm(np.diff(xy, axis=0), axis=1)))
    result["horizontal_error_m"] = float(np.linalg.norm(seen["estimate"] - xy[-1]))
    result["status"] = seen["status"]
    return result


@pytest.fixture(scope="session")
def preset_walks() -> dict[str, dict[str, Any]]:
    """The walk of ``_PRESET_ROUTE`` with the ideal and the realistic sensors (seed 6)."""
    return {name: _preset_walk(name) for name in ("ideal", "realistic")}


def test_realistic_sensors_walk_without_falling_and_count_every_fault(preset_walks):
    real = preset_walks["realistic"]
    assert not real["fell"], real["fell_at_s"]
    assert real["distance_m"] > 2.0
    st = real["status"]
    assert st.stale_imu_samples > 0 and st.repeated_states > 0
    assert st.force_calibrations >= 1
    ideal = preset_walks["ideal"]["status"]
    assert ideal.stale_imu_samples == 0 and ideal.repeated_states == 0


def test_realistic_estimates_stay_within_1_5x_of_the_ideal_ones(preset_walks):
    ideal, real = preset_walks["ideal"], preset_walks["realistic"]
    # Height MAE and horizontal odometry (% of the distance walked); 5 mm / 0.5 % floors keep
    # the ratio meaningful where the ideal figure is at the noise level.
    h_i = ideal["estimation"]["base_position_mae_m"][2]
    h_r = real["estimation"]["base_position_mae_m"][2]
    assert h_r <= 1.5 * max(h_i, 0.005), (h_r, h_i)
    odo_i = 100 * ideal["horizontal_error_m"] / ideal["distance_m"]
    odo_r = 100 * real["horizontal_error_m"] / real["distance_m"]
    assert odo_r <= 1.5 * max(odo_i, 0.5), (odo_r, odo_i)
    acc_i = ideal["estimation"]["contact_accuracy"]
    acc_r = real["estimation"]["contact_accuracy"]
    assert acc_r >= acc_i - 0.03, (acc_r, acc_i)


# --- the onboard runner's log records carry the fault counters -----------------------------


def test_runner_log_records_carry_the_fault_counters_and_the_force_model_of_the_status():
    from proprio_safe.go1.logs.records import RUNNER_RECORD
    from proprio_safe.go1.logs.runner_row import RunnerRow

    faults = SensorFaults(imu_stale_prob=0.05, lost_state_prob=0.05, foot_force_offset_std=20.0)
    _, ctl, _ = _walk(faults, phases=((STAND, 0.6),))
    st = ctl.status()
    assert st.stale_imu_samples > 0 and st.repeated_states > 0 and st.force_calibrations > 0
    row = RunnerRow()
    row.status.read(ctl)
    rec = np.frombuffer(bytes(row.buffer), RUNNER_RECORD)[0]
    assert rec["stale_imu_samples"] == st.stale_imu_samples
    assert rec["repeated_states"] == st.repeated_states
    assert rec["force_calibrations"] == st.force_calibrations
    np.testing.assert_allclose(rec["force_offsets"], st.force_offsets, rtol=1e-6)
    np.testing.assert_allclose(rec["force_gains"], st.force_gains, rtol=1e-6)
    row.status.clear()  # a tick without a status: zero counters, NaN force model
    rec = np.frombuffer(bytes(row.buffer), RUNNER_RECORD)[0]
    assert rec["repeated_states"] == 0 and np.isnan(rec["force_gains"]).all()
    # A status without the fault fields (an older controller, a test double): the same.
    row.status.read(type("Old", (), {"status": lambda self: {"mpc_solves": 3}})())
    rec = np.frombuffer(bytes(row.buffer), RUNNER_RECORD)[0]
    assert rec["stale_imu_samples"] == 0 and np.isnan(rec["force_offsets"]).all()
    # A counter beyond uint32 saturates.
    full = dict(st.to_dict(), stale_imu_samples=2**40)
    row.status.read(type("Big", (), {"status": lambda self: full})())
    rec = np.frombuffer(bytes(row.buffer), RUNNER_RECORD)[0]
    assert rec["stale_imu_samples"] == 2**32 - 1 and rec["repeated_states"] == st.repeated_states


def test_a_version_1_runner_log_is_still_read_with_the_fault_columns_filled(tmp_path):
    import struct

    from proprio_safe.go1.logs.log import MAGIC, LogWriter, read_log
    from proprio_safe.go1.logs.records import RUNNER_FIELDS_SINCE_V2, RUNNER_RECORD

    v1 = np.dtype([(n, RUNNER_RECORD.fields[n][0]) for n in RUNNER_RECORD.names
                   if n not in RUNNER_FIELDS_SINCE_V2])
    path = tmp_path / "old.log"
    with LogWriter(path, v1, kind="runner") as w:
        rec = np.zeros(1, v1)
        for k in range(3):
            rec["loop_tick"] = k
            w.append(rec.tobytes())
    data = bytearray(path.read_bytes())
    struct.pack_into("<I", data, len(MAGIC), 1)  # what a version-1 writer wrote
    path.write_bytes(bytes(data))
    log = read_log(path)
    assert log["meta"]["format_version"] == 1 and log["meta"]["records"] == 3
    np.testing.assert_array_equal(log["loop_tick"], [0, 1, 2])
    assert (log["stale_imu_samples"] == 0).all() and log["force_gains"].shape == (3, 4)
    assert np.isnan(log["force_gains"]).all()


# --- command line ----------------------------------------------------------------------------


def test_walk_takes_a_sensor_preset_or_a_sensors_toml_and_names_a_bad_one(tmp_path, capsys):
    from proprio_safe.cli import build_parser
    from proprio_safe.cli.args import UsageError
    from proprio_safe.cli.walk import load_sensors

    parser = build_parser()
    args = parser.parse_args(["walk", "--sensors", "realistic"])
    assert load_sensors(args) == (SensorConfig.realistic(), "realistic")
    assert load_sensors(parser.parse_args(["walk"]))[1] == "ideal"
    with pytest.raises(SystemExit):
        parser.parse_args(["walk", "--sensors", "noisy"])
    assert "--sensors: 'noisy' is not a sensor preset (expected one of ideal, realistic)" in (
        capsys.readouterr().err)
    p = tmp_path / "s.toml"
    p.write_text('[sensors]\npreset = "realistic"\n[sensors.faults]\nimu_stale_prob = 0.0\n')
    sensors, label = load_sensors(parser.parse_args(["walk", "--sensors-file", str(p)]))
    assert sensors.faults.imu_stale_prob == 0.0 and sensors.faults.lost_state_prob > 0
    assert label == str(p)
    p.write_text('[sensors]\nprest = "realistic"\n')
    with pytest.raises(UsageError, match="--sensors-file: .*unknown keys.*prest"):
        load_sensors(parser.parse_args(["walk", "--sensors-file", str(p)]))
    with pytest.raises(UsageError, match="cannot be combined"):
        load_sensors(parser.parse_args(["walk", "--sensors", "ideal", "--sensors-file", str(p)]))


def test_a_lifted_foot_still_decided_in_contact_does_not_tilt_the_plane_fitted_through_the_feet():
    # Own model, 1 m/s, realistic sensors, seed 0: at 12.4 s the map under the trunk is too sparse
    # for PCA, the plane is fitted through the feet in contact, and a foot the controller lifts
    # keeps its contact decision (P(c) 0.12-0.24 above the off threshold, because the plane fitted
    # through it stays close to it). Fitted through that foot the plane tilted 50 deg on flat
    # ground and the robot fell at 12.7 s; the plane's fallback takes the planted feet only.
    tilt = {"max_deg": 0.0}

    def watch(_sim, controller) -> None:
        n = np.asarray(controller.status().plane_normal, dtype=float)
        deg = float(np.degrees(np.arccos(n[2] / np.linalg.norm(n))))
        tilt["max_deg"] = max(tilt["max_deg"], deg)

    result = run_walk("flat", command=Command(vx=1.0), seconds=13.5, seed=0,
                      sensors=sensor_preset("realistic"), frame_callback=watch, frame_every=5)
    assert not result["fell"], result["fell_at_s"]
    assert tilt["max_deg"] < 10.0, tilt
