"""Bad controller inputs are refused with errors that name the field; outputs stay finite and
within the motor limits."""

import numpy as np
import pytest

from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command, Controller
from proprio_safe.lowlevel import TORQUE_LIMITS
from proprio_safe.sim import Go1Sim


@pytest.fixture()
def standing():
    sim = Go1Sim("flat", seed=3)
    state = sim.reset()
    controller = Controller(ControllerConfig())
    controller.reset(state, position=sim.truth().base_pos)
    return sim, state, controller


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("q", np.r_[np.zeros(3), np.nan, np.zeros(8)], r"low_state\.q\[3\]: value NaN"),
        ("dq", np.r_[np.zeros(11), np.inf], r"low_state\.dq\[11\]: value inf is not finite"),
        ("gyroscope", np.zeros(2), r"low_state\.gyroscope: got 2 values, expected 3"),
        ("foot_force", np.zeros(5), r"low_state\.foot_force: got 5 values, expected 4"),
        ("quaternion", np.array([2.0, 0, 0, 0]), r"low_state\.quaternion \(norm\)"),
        ("accelerometer", np.array([0.0, np.nan, 9.8]), r"low_state\.accelerometer\[1\]"),
    ],
)
def test_bad_lowstate_field_is_refused_naming_the_field(standing, field, value, message):
    _, state, controller = standing
    bad = state.copy()
    setattr(bad, field, value)
    with pytest.raises(ValueError, match=message):
        controller.step(bad, Command())


@pytest.mark.parametrize(
    "command, message",
    [
        (Command(vx=float("nan")), r"command\.vx: value NaN is not finite"),
        (Command(vy=3.0), r"command\.vy: value 3 is outside the allowed range \[-1, 1\]"),
        (Command(gait="gallop"), r'command\.gait: "gallop" is not one of'),
        (Command(body_height=0.5), r"command\.body_height"),
    ],
)
def test_bad_command_is_refused_naming_the_field(standing, command, message):
    _, state, controller = standing
    with pytest.raises(ValueError, match=message):
        controller.step(state, command)


def test_truth_state_source_without_a_base_state_is_refused():
    sim = Go1Sim("flat", seed=3)
    state = sim.reset()
    controller = Controller(ControllerConfig(state_source="truth"))
    controller.reset(state, position=sim.truth().base_pos)
    with pytest.raises(ValueError, match="base: state_source is 'truth'"):
        controller.step(state, Command())


def test_a_refused_input_leaves_the_controller_working_and_outputs_bounded(standing):
    sim, state, controller = standing
    bad = state.copy()
    bad.q = np.full(12, np.nan)
    for tick in range(1500):
        if tick == 700:
            with pytest.raises(ValueError):
                controller.step(bad, Command(vx=0.3))
        motor = controller.step(state, Command(vx=0.3))
        for name in ("tau", "q", "dq", "kp", "kd"):
            assert np.all(np.isfinite(getattr(motor, name))), (tick, name)
        assert np.all(np.abs(motor.tau) <= TORQUE_LIMITS + 1e-12), tick
        state = sim.step(motor)
    assert not sim.fell()
    assert sim.truth().base_pos[0] > 0.5


def test_lowstate_fields_as_lists_or_strided_views_give_the_same_commands(standing):
    import dataclasses

    sim, state, controller = standing
    other = Controller(ControllerConfig())
    other.reset(state, position=sim.truth().base_pos)
    for tick in range(20):
        motor = controller.step(state, Command(vx=0.3))
        as_lists = dataclasses.replace(state, q=state.q.tolist(), foot_force=list(state.foot_force))
        strided = dataclasses.replace(state, gyroscope=np.repeat(state.gyroscope, 2)[::2])
        same = other.step(strided if tick % 2 else as_lists, Command(vx=0.3))
        for name in ("tau", "q", "dq", "kp", "kd"):
            np.testing.assert_array_equal(getattr(same, name), getattr(motor, name))
        state = sim.step(motor)
