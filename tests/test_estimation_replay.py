"""Offline replay of a recorded LowState stream equals the controller's online estimates."""

import numpy as np
import pytest

from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command, Controller
from proprio_safe.estimation import replay
from proprio_safe.sim import Go1Sim


def test_replayed_estimates_equal_the_online_ones_on_a_slope_walk():
    sim = Go1Sim("paper_slopes", seed=11)
    state = sim.reset()
    start = sim.truth().base_pos.copy()
    controller = Controller(ControllerConfig())
    controller.reset(state, position=start)
    recorded, swing, online = [], [], []
    for _ in range(1500):
        recorded.append(state.copy())
        motor = controller.step(state, Command(vx=0.4))
        swing.append(controller.scheduled_swing())
        online.append(controller.status().estimate_position)
        state = sim.step(motor)
    assert any(any(s) for s in swing), "the walk swung no leg"
    offline = replay(recorded, start, ControllerConfig(), swing)
    np.testing.assert_array_equal(offline["position"], np.asarray(online))
    assert np.all(np.isfinite(offline["plane_normal"]))
    assert offline["map"]["known"].any()


def _flat_walk(seed, ticks, vx=0.4):
    """A ``vx`` m/s trot on flat ground: its LowStates, start position and swing schedule (and
    the simulator, for its truth at the end)."""
    sim = Go1Sim("flat", seed=seed)
    state = sim.reset()
    start = sim.truth().base_pos.copy()
    controller = Controller(ControllerConfig())
    controller.reset(state, position=start)
    recorded, swing = [], []
    for _ in range(ticks):
        recorded.append(state.copy())
        state = sim.step(controller.step(state, Command(vx=vx)))
        swing.append(controller.scheduled_swing())
    return recorded, start, swing, sim


@pytest.fixture(scope="module")
def flat_walk():
    """2 s of a 0.4 m/s trot on flat ground (seed 3), replayed by several tests."""
    return _flat_walk(3, 1000)


def test_replay_without_the_schedule_differs_but_stays_close(flat_walk):
    """The schedule only removes lifting legs from the odometry: without it the estimate is
    still sound (a log from another controller), just not identical."""
    recorded, start, swing, _ = flat_walk
    with_schedule = replay(recorded, start, ControllerConfig(), swing)
    without = replay(recorded, start, ControllerConfig())
    gap = np.abs(with_schedule["position"] - without["position"]).max()
    assert 0.0 < gap < 0.05, gap


def test_touchdown_ramp_setting_reaches_the_estimator(flat_walk):
    from proprio_safe.config import EstimatorConfig

    recorded, start, swing, _ = flat_walk
    ramped = replay(recorded, start, ControllerConfig(), swing)
    at_once = replay(
        recorded, start, ControllerConfig(estimator=EstimatorConfig(touchdown_ramp_s=0.0)), swing
    )
    assert np.abs(ramped["velocity"] - at_once["velocity"]).max() > 1e-4


def test_foot_compliance_removes_most_of_the_height_drift_of_a_fast_trot():
    from proprio_safe.config import EstimatorConfig

    recorded, start, swing, sim = _flat_walk(0, 3000, vx=1.0)
    true_z = sim.truth().base_pos[2]  # one 2 ms tick after the last replayed state
    rigid = replay(recorded, start, ControllerConfig(), swing)
    soft = replay(
        recorded, start, ControllerConfig(estimator=EstimatorConfig(foot_compliance=2.4e-5)), swing
    )
    drift_rigid = abs(rigid["position"][-1, 2] - true_z)
    drift_soft = abs(soft["position"][-1, 2] - true_z)
    assert drift_soft < 0.5 * drift_rigid, (drift_soft, drift_rigid)


def test_replay_with_a_short_schedule_names_the_tick():
    import pytest

    sim = Go1Sim("flat", seed=3)
    state = sim.reset()
    with pytest.raises(ValueError, match="scheduled_swing: ends at tick 1"):
        replay([state, state], sim.truth().base_pos, ControllerConfig(), [(False,) * 4])


def test_replay_of_an_empty_stream_is_an_error():
    import pytest

    with pytest.raises(ValueError, match="states: the stream is empty"):
        replay([], np.zeros(3))
