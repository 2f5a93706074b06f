"""Go1 safety layer: the SDK's Safety functions reproduced exactly (checked against the
unitree_legged_sdk 3.8 binding on the same random inputs), and the outgoing-command guards (the
runner's fused pass deciding as the guards do)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from proprio_safe.controller import Command, Controller
from proprio_safe.go1.protocol.wire import POS_STOP_F
from proprio_safe.go1.runner.standup import STAND_Q
from proprio_safe.go1.safety.guard import SAFETY_NAN, SAFETY_TORQUE, CommandSafety
from proprio_safe.go1.safety.sdk import (
    GO1_LIMITS,
    SAFETY_OK,
    SAFETY_TRIPPED,
    Go1Safety,
    TorqueGuard,
    UnsafeCommandError,
    check_finite_command,
)
from proprio_safe.lowlevel import NUM_MOTORS, TORQUE_LIMITS, LowState, MotorCommand


def make_state(q=None, dq=None, tau_est=None) -> LowState:
    z = np.zeros(NUM_MOTORS)
    return LowState(
        quaternion=np.array([1.0, 0, 0, 0]),
        gyroscope=np.zeros(3),
        accelerometer=np.array([0, 0, 9.81]),
        q=z.copy() if q is None else np.asarray(q, dtype=np.float64),
        dq=z.copy() if dq is None else np.asarray(dq, dtype=np.float64),
        tau_est=z.copy() if tau_est is None else np.asarray(tau_est, dtype=np.float64),
        foot_force=np.zeros(4),
    )


def servo_command() -> MotorCommand:
    cmd = MotorCommand.zeros()
    cmd.q[:] = np.tile([0.0, 0.9, -1.8], 4)
    cmd.kp[:], cmd.kd[:] = 20.0, 0.5
    return cmd


def test_joint_limits_are_the_go1_values_with_right_hips_mirrored():
    ranges = GO1_LIMITS.ranges()
    assert ranges[1] == (-0.663, 2.966) and ranges[2] == (-2.721, -0.837)
    assert ranges[0] == (1.047 * -1, 1.047) and ranges[3] == (-1.047, 1.047)
    asym = type(GO1_LIMITS)(hip_max=0.8, hip_min=-0.5)
    assert asym.ranges()[0] == (-0.8, 0.5) and asym.ranges()[3] == (-0.5, 0.8)
    assert asym.ranges()[6] == (-0.8, 0.5) and asym.ranges()[9] == (-0.5, 0.8)


def test_position_limit_clamps_every_motor_including_pos_stop_f():
    cmd = servo_command()
    cmd.q[1] = POS_STOP_F
    cmd.q[2] = -5.0
    Go1Safety().position_limit(cmd)
    assert cmd.q[1] == np.float32(2.966) and cmd.q[2] == np.float32(-2.721)
    assert (cmd.mode == 0x0A).all()


def test_power_protect_trips_on_the_sixth_consecutive_over_limit_call_and_recovers():
    safety, cmd = Go1Safety(), servo_command()
    over = make_state(dq=np.full(12, 10.0), tau_est=np.full(12, 1.0))  # 120 W > 100 W
    under = make_state()
    results = [safety.power_protect(cmd, over, 1) for _ in range(6)]
    assert results == [SAFETY_OK] * 5 + [SAFETY_TRIPPED] and (cmd.mode == 0).all()
    cmd.mode[:] = 0x0A
    assert [safety.power_protect(cmd, under, 1) for _ in range(2)] == [SAFETY_OK, SAFETY_OK]
    assert safety.over_power_count == 4 and (cmd.mode == 0x0A).all()


def test_position_protect_trips_outside_the_shrunk_range():
    safety = Go1Safety()
    cmd = servo_command()
    q = np.tile([0.0, 0.9, -1.8], 4)
    assert safety.position_protect(cmd, make_state(q=q)) == SAFETY_OK
    q[8] = -0.837 - 0.087 + 0.001  # RR calf beyond max - limit
    assert safety.position_protect(cmd, make_state(q=q)) == SAFETY_TRIPPED
    assert (cmd.mode == 0).all()


# ---------------------------------------------------------------- guards


@pytest.mark.parametrize("field", ["tau", "q", "dq", "kp", "kd"])
def test_finite_guard_names_the_motor_of_a_nan(field):
    cmd = servo_command()
    getattr(cmd, field)[10] = np.nan
    with pytest.raises(UnsafeCommandError, match=rf"{field}\[10\] \(RL_thigh\): value nan"):
        check_finite_command(cmd)


def test_finite_guard_rejects_negative_gains_and_unknown_modes_and_passes_a_good_command():
    check_finite_command(servo_command())
    cmd = servo_command()
    cmd.kd[0] = -0.1
    with pytest.raises(UnsafeCommandError, match=r"kd\[0\] \(FR_hip\)"):
        check_finite_command(cmd)
    cmd = servo_command()
    cmd.mode[5] = 0x08
    with pytest.raises(UnsafeCommandError, match="mode.*motor 5"):
        check_finite_command(cmd)


def test_torque_guard_rejects_feed_forward_beyond_the_motor_limit():
    guard = TorqueGuard()
    cmd = servo_command()
    cmd.tau[2] = 35.5
    guard.check(cmd)
    cmd.tau[2] = 35.6
    with pytest.raises(UnsafeCommandError, match=r"FR_calf \(motor 2\): feed-forward torque 35.6"):
        guard.check(cmd)


def test_torque_guard_with_state_checks_the_motor_law_torque():
    guard = TorqueGuard()
    cmd = servo_command()
    state = make_state(q=cmd.q - 1.0)  # kp 20 x 1 rad = 20 N m: within every limit
    guard.check(cmd, state)
    cmd.kp[4] = 30.0  # FL_thigh: 30 N m > 23.7
    with pytest.raises(UnsafeCommandError, match="FL_thigh .*motor-law torque 30.0"):
        guard.check(cmd, state)
    cmd = servo_command()
    cmd.mode[:] = 0x00
    cmd.kp[4] = 30.0  # ignored in damping mode: -kd dq only
    guard.check(cmd, state)
    with pytest.raises(UnsafeCommandError, match="FR_hip"):
        guard.check(cmd, make_state(dq=np.full(12, 100.0)))  # 0.5 x 100 = 50 N m


def test_torque_guard_treats_nan_as_over_the_limit_and_rejects_bad_limits():
    cmd = servo_command()
    cmd.tau[0] = np.nan
    with pytest.raises(UnsafeCommandError, match="FR_hip"):
        TorqueGuard().check(cmd)
    with pytest.raises(ValueError, match="TorqueGuard.limits"):
        TorqueGuard(limits=-TORQUE_LIMITS)


def test_python_and_rust_torque_limits_are_the_same_per_joint_values():
    # The controller (rust/src/robot.rs) clamps to robot::TORQUE_LIMITS, the guard checks
    # lowlevel.TORQUE_LIMITS: one set of numbers, or the two disagree at the limit.
    source = (Path(__file__).parents[1] / "rust" / "src" / "robot.rs").read_text()
    match = re.search(r"pub const TORQUE_LIMITS: \[f64; JOINTS_PER_LEG\] = \[([^\]]*)\];", source)
    assert match, "robot::TORQUE_LIMITS not found in rust/src/robot.rs"
    rust = [float(v) for v in match.group(1).split(",")]
    np.testing.assert_array_equal(TORQUE_LIMITS, np.tile(rust, 4))


def clamped_like_the_controller(total, damping, limit):
    """tau_ff as rust/src/controller/mod.rs computes it: the motor-law torque at the state
    clamped to the limit, minus the damping part the motor adds."""
    return np.clip(np.clip(total, -limit, limit) - damping, -limit, limit)


def test_torque_guard_passes_commands_clamped_exactly_at_the_limit_and_fails_1e_3_over():
    rng = np.random.default_rng(5)
    guard = TorqueGuard()
    for _ in range(200):
        state = make_state(dq=rng.uniform(-20, 20, NUM_MOTORS))
        cmd = MotorCommand.zeros()
        cmd.q[:] = state.q  # kp 0, q_des = q: as the controller's stance and swing commands
        sign = rng.choice([-1.0, 1.0], NUM_MOTORS)
        # damping toward the saturated side, |damping| <= 20 N m: the clamped tau_ff stays
        # within the limit, so the motor law lands on the limit itself
        cmd.dq[:] = state.dq + sign * rng.uniform(0, 20, NUM_MOTORS)
        cmd.kd[:] = rng.uniform(0.0, 1.0, NUM_MOTORS)
        damping = cmd.kd * (cmd.dq - state.dq)
        total = sign * rng.uniform(40, 80, NUM_MOTORS)  # saturated
        cmd.tau[:] = clamped_like_the_controller(total, damping, TORQUE_LIMITS)
        torque = guard.torque(cmd, state)
        assert np.abs(np.abs(torque) - TORQUE_LIMITS).max() < 1e-12  # at the limit, round-off
        guard.check(cmd, state)  # passes: only float round-off past the limit
        over = cmd.copy()
        m = int(rng.integers(NUM_MOTORS))
        over.tau[m] += 1e-3 * np.sign(torque[m])
        with pytest.raises(UnsafeCommandError, match=rf"motor {m}\): motor-law torque"):
            guard.check(over, state)


def test_torque_guard_judges_a_command_at_the_state_it_was_computed_from_not_a_newer_one():
    guard = TorqueGuard()
    computed_at = make_state(dq=np.full(NUM_MOTORS, -2.0))
    cmd = MotorCommand.zeros()
    cmd.q[:], cmd.kd[:] = computed_at.q, 1.0  # damping kd (0 - dq) = +2 N m at that state
    cmd.tau[:] = clamped_like_the_controller(np.full(NUM_MOTORS, 50.0), 2.0, TORQUE_LIMITS)
    guard.check(cmd, computed_at)  # at the limit at the state the controller saw
    moved = make_state(dq=np.full(NUM_MOTORS, -2.5))  # a late loop: the joints moved on
    with pytest.raises(UnsafeCommandError, match="exceeds the limit"):
        guard.check(cmd, moved)  # the same command is 0.5 N m over at the newer state


def test_controller_commands_stay_within_the_motor_limits_at_the_state_they_were_computed_from():
    controller = Controller()
    stand = make_state(q=STAND_Q.copy())
    stand.foot_force[:] = 30.0
    controller.reset(stand)
    guard = TorqueGuard()
    checked = 0
    for _ in range(60):
        swing = np.asarray(controller.status().scheduled_swing, dtype=bool)
        state = make_state(q=STAND_Q.copy())
        state.foot_force[:] = 30.0
        for leg in np.flatnonzero(swing):  # a swing thigh moving fast (a stumble, a kick)
            state.dq[3 * leg + 1] = 60.0
        cmd = controller.step(state, Command(vx=0.3))
        guard.check(cmd, state)
        checked += int(swing.any())
    assert checked > 10


# ---------------------------------------------------------------- against the SDK (real peer)

sdk = pytest.importorskip(
    "unitree_legged_sdk.robot_interface",
    reason="the unitree-legged-sdk wheel exists for CPython 3.11 on x86_64 only",
)


def f32(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float32).astype(np.float64)


def to_sdk(cmd: MotorCommand, state: LowState):
    low_cmd, low_state = sdk.LowCmd(), sdk.LowState()
    for i in range(NUM_MOTORS):
        m = low_cmd.motorCmd[i]  # struct elements are live references
        m.mode, m.q, m.dq = int(cmd.mode[i]), float(cmd.q[i]), float(cmd.dq[i])
        m.tau, m.Kp, m.Kd = float(cmd.tau[i]), float(cmd.kp[i]), float(cmd.kd[i])
        s = low_state.motorState[i]
        s.q, s.dq, s.tauEst = float(state.q[i]), float(state.dq[i]), float(state.tau_est[i])
    return low_cmd, low_state


def sdk_modes(low_cmd) -> list[int]:
    return [low_cmd.motorCmd[i].mode for i in range(NUM_MOTORS)]


def test_position_limit_equals_the_sdk_on_random_commands():
    rng = np.random.default_rng(11)
    ours, theirs = Go1Safety(), sdk.Safety(sdk.LeggedType.Go1)
    for _ in range(300):
        cmd = servo_command()
        cmd.q[:] = rng.uniform(-4.0, 5.0, NUM_MOTORS)
        special = rng.random(NUM_MOTORS)
        cmd.q[special < 0.1] = POS_STOP_F
        cmd.q[special > 0.95] = np.nan
        low_cmd, _ = to_sdk(cmd, make_state())
        theirs.PositionLimit(low_cmd)
        ours.position_limit(cmd)
        got = np.array([low_cmd.motorCmd[i].q for i in range(NUM_MOTORS)])
        np.testing.assert_array_equal(f32(cmd.q), got)


def test_power_protect_equals_the_sdk_over_random_call_sequences():
    rng = np.random.default_rng(12)
    calls = trips = 0
    for _ in range(20):
        ours, theirs = Go1Safety(), sdk.Safety(sdk.LeggedType.Go1)
        for _ in range(60):
            factor = int(rng.integers(-3, 14))
            limit = min(max(factor, 1), 10) * 100.0
            tau = np.round(rng.uniform(-30, 30, NUM_MOTORS) * 256) / 256  # on the wire grid
            dq = rng.uniform(-1, 1, NUM_MOTORS)
            dq *= limit * rng.uniform(0.6, 1.4) / np.abs(tau * dq).sum()
            if rng.random() < 0.05:
                dq[3] = np.nan  # NaN power: the SDK keeps its counter
            state, cmd = make_state(dq=f32(dq), tau_est=tau), servo_command()
            low_cmd, low_state = to_sdk(cmd, state)
            expected = theirs.PowerProtect(low_cmd, low_state, factor)
            assert ours.power_protect(cmd, state, factor) == expected
            assert cmd.mode.tolist() == sdk_modes(low_cmd)
            calls, trips = calls + 1, trips + (expected == SAFETY_TRIPPED)
    assert 0.1 * calls < trips < 0.9 * calls  # both outcomes were exercised


def test_position_protect_equals_the_sdk_near_every_bound():
    rng = np.random.default_rng(13)
    ours, theirs = Go1Safety(), sdk.Safety(sdk.LeggedType.Go1)
    trips = 0
    for n in range(400):
        limit = float(rng.choice([0.087, 0.0, 0.2, -0.05, rng.uniform(0, 0.3)]))
        lower, upper = GO1_LIMITS.protect_bounds(limit)
        q = np.tile([0.0, 0.9, -1.8], 4)
        m = int(rng.integers(0, NUM_MOTORS))
        bound = lower[m] if rng.random() < 0.5 else upper[m]
        q[m] = bound + rng.choice([0.0, rng.uniform(-0.01, 0.01), rng.uniform(-1e-7, 1e-7)])
        state, cmd = make_state(q=f32(q)), servo_command()
        low_cmd, low_state = to_sdk(cmd, state)
        expected = theirs.PositionProtect(low_cmd, low_state, limit)
        assert ours.position_protect(cmd, state, limit) == expected, (n, m, q[m], limit)
        assert cmd.mode.tolist() == sdk_modes(low_cmd)
        trips += expected == SAFETY_TRIPPED
    assert 40 < trips < 360


def _exact_guards(cmd: MotorCommand, state: LowState) -> bool:
    """The NaN and torque guards themselves (what the fused pass must agree with)."""
    try:
        check_finite_command(cmd)
        TorqueGuard().check(cmd, state)
    except UnsafeCommandError:
        return False
    return True


def _adversarial_commands(rng: np.random.Generator):
    """Good commands, and each way a command can fail or confuse a fast path."""
    stand = np.tile([0.0, 0.9, -1.8], 4)
    for _ in range(200):
        scale = rng.choice([0.2, 3.0])  # within the limits, and often beyond them
        cmd = MotorCommand(tau=rng.uniform(-5, 5, 12) * scale, q=stand + rng.normal(0, 0.1, 12),
                           dq=rng.normal(0, 0.5, 12), kp=rng.uniform(0, 30, 12),
                           kd=rng.uniform(0, 2, 12))
        yield cmd
        i, field = int(rng.integers(12)), str(rng.choice(["tau", "q", "dq", "kp", "kd"]))
        for bad in (np.nan, np.inf, -np.inf, -1.0):
            c = cmd.copy()
            getattr(c, field)[i] = bad
            c.kp[(i + 1) % 12] = 0.0
            yield c
        c = cmd.copy()
        c.kp[i], c.q[i] = 0.0, np.nan  # 0 * NaN: still NaN
        yield c
        c = cmd.copy()
        c.mode[i] = 0x00  # a damping motor: only the guards judge it
        yield c
        c = cmd.copy()
        c.tau = np.float32(c.tau)  # another dtype
        yield c
        c = cmd.copy()
        c.kd = np.array([0.5])  # would broadcast
        yield c


def test_the_fused_guard_pass_decides_as_the_nan_and_torque_guards_do():
    rng = np.random.default_rng(11)
    stand = np.tile([0.0, 0.9, -1.8], 4)
    passed = failed = 0
    for cmd in _adversarial_commands(rng):
        state = make_state(q=stand + rng.normal(0, 0.1, 12), dq=rng.normal(0, 0.5, 12))
        if rng.random() < 0.05:
            state.dq[int(rng.integers(12))] = np.nan
        safety = CommandSafety(power_factor=10, position_limit=0.087)
        expected = _exact_guards(cmd, state)
        fast = safety._guards_pass(cmd, state)
        assert not fast or expected  # the fused pass never admits what the guards reject
        plain = all(getattr(cmd, f).dtype == np.float64 and getattr(cmd, f).shape == (12,)
                    for f in ("tau", "q", "dq", "kp", "kd")) and (cmd.mode == 0x0A).all()
        assert fast == expected or not plain  # and takes every plain command the guards pass
        code = safety.check(cmd, state, position_protect=False)
        assert (code not in (SAFETY_NAN, SAFETY_TORQUE)) == expected
        passed += expected
        failed += not expected
    assert passed > 150 and failed > 900


def test_the_fused_guard_pass_admits_a_command_clamped_exactly_at_the_limit():
    state = make_state(q=np.tile([0.0, 0.9, -1.8], 4), dq=np.full(12, 0.7))
    cmd = MotorCommand(tau=np.zeros(12), q=state.q + 0.1, dq=np.zeros(12),
                       kp=np.full(12, 40.0), kd=np.full(12, 0.9))
    # tau_ff = limit - (kp (q_des - q) + kd (dq_des - dq)), as a clamping controller computes it
    cmd.tau = TORQUE_LIMITS - (cmd.kp * (cmd.q - state.q) + cmd.kd * (cmd.dq - state.dq))
    safety = CommandSafety(power_factor=10, position_limit=0.087)
    assert safety._guards_pass(cmd, state) and _exact_guards(cmd, state)
    cmd.tau[4] += 1e-3
    assert not safety._guards_pass(cmd, state) and not _exact_guards(cmd, state)
    assert safety.check(cmd, state, position_protect=False) == SAFETY_TORQUE
