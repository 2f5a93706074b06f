"""Offline replay of a recorded LowState stream equals the controller's online estimates."""

import numpy as np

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
    recorded, online = [], []
    for _ in range(1500):
        recorded.append(state.copy())
        motor = controller.step(state, Command(vx=0.4))
        online.append(controller.status()["estimate_position"])
        state = sim.step(motor)
    offline = replay(recorded, start, ControllerConfig())
    np.testing.assert_array_equal(offline["position"], np.asarray(online))
    assert np.all(np.isfinite(offline["plane_normal"]))
    assert offline["map"]["known"].any()


def test_replay_of_an_empty_stream_is_an_error():
    import pytest

    with pytest.raises(ValueError, match="states: the stream is empty"):
        replay([], np.zeros(3))
