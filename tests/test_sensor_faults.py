"""Go1 sensor faults of the simulator (proprio_safe.sim.faults) and the estimator's handling."""

import numpy as np
import pytest

from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command, Controller
from proprio_safe.sim import Go1Sim, SensorConfig
from proprio_safe.sim.faults import SensorFaults
from proprio_safe.sim.scene import load_scene


def _walk(faults: SensorFaults, seconds: float = 2.0):
    sim = Go1Sim(load_scene("flat"), seed=3, sensors=SensorConfig(faults=faults))
    state = sim.reset()
    ctl = Controller(ControllerConfig())
    ctl.reset(state, position=sim.truth().base_pos)
    states = []
    for _ in range(int(round(seconds / sim.control_dt))):
        state = sim.step(ctl.step(state, Command(vx=0.5)))
        states.append(state)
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
    with pytest.raises(ValueError, match="unknown keys"):
        SensorFaults.from_dict({"imu_stale": 0.1})
    with pytest.raises(ValueError, match="imu_stale_prob"):
        SensorFaults(imu_stale_prob=2.0)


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
    assert ctl.status().stale_imu_samples >= lost  # a repeated state repeats its IMU
    assert not sim.fell() and sim.truth().base_pos[0] > 0.6


def test_encoder_quantisation_rounds_joint_angles_and_the_robot_keeps_walking():
    res = 1e-3
    sim, _, states = _walk(SensorFaults(encoder_resolution_rad=res), seconds=1.0)
    q = np.asarray(states[-1].q)
    assert np.allclose(q / res, np.round(q / res), atol=1e-6)
    assert not sim.fell() and sim.truth().base_pos[0] > 0.25


def test_foot_force_offsets_are_per_leg_and_the_estimator_keeps_contact_and_walking():
    faults = SensorFaults(foot_force_offset_std=20.0, foot_force_scale_std=0.1)
    sim, ctl, _ = _walk(faults)
    off = sim._sensors.faults.force_offset
    assert np.ptp(off) > 5.0
    assert not sim.fell() and sim.truth().base_pos[0] > 0.6
