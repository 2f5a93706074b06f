"""Parts of the onboard runner: the fixed-rate clock and its statistics, the stand-up
trajectory, the remote mapping, the safety layer and the runner configuration file."""

from __future__ import annotations

import dataclasses
import os
import time

import numpy as np
import pytest

from proprio_safe.config import ConfigError
from proprio_safe.go1.link.rate import FixedRateClock, LoopTiming
from proprio_safe.go1.protocol.remote import WirelessRemote
from proprio_safe.go1.runner.config import RunnerConfig, TeleopConfig, load_runner_config
from proprio_safe.go1.runner.realtime import RealtimeSettings, RealtimeSetupError
from proprio_safe.go1.runner.standup import STAND_Q, StandUp
from proprio_safe.go1.runner.teleop import RemoteTeleop
from proprio_safe.go1.safety.guard import (
    SAFETY_NAN,
    SAFETY_POSITION,
    SAFETY_POWER,
    SAFETY_TORQUE,
    CommandSafety,
    CommWatchdog,
)
from proprio_safe.lowlevel import LowState, MotorCommand
from proprio_safe.sim.go1_model import pose_q


def test_clock_keeps_an_absolute_schedule_and_skips_missed_deadlines():
    clock = FixedRateClock(0.002, spin_s=0.0002)
    t0 = clock.start()
    scheduled = [clock.wait()[0] for _ in range(3)]
    # Deadlines are monotonic-clock seconds (thousands of seconds of uptime): 1 ns tolerance,
    # well above the float64 spacing there (~1e-12 s) and far below any timing that matters.
    np.testing.assert_allclose(np.array(scheduled) - t0, [0.0, 0.002, 0.004], atol=1e-9)
    missed_deadline = clock.deadline
    time.sleep(0.0075)  # a stall of several periods
    sched, start = clock.wait()
    assert clock.missed == int((start - missed_deadline) // 0.002) >= 1
    assert 0.0 <= start - sched < 0.002  # the tick counts from the last deadline it passed
    k = (sched - t0) / 0.002
    assert k == pytest.approx(round(k), abs=1e-6)  # still on the original grid
    assert clock.deadline == pytest.approx(sched + 0.002, abs=1e-9)


def test_loop_timing_statistics_and_overruns():
    timing = LoopTiming(0.002, capacity=4)
    for k, (late, work) in enumerate([(0.0, 0.001), (0.0005, 0.001), (0.0, 0.003), (0.0, 0.001),
                                      (0.0001, 0.001)]):
        start = 0.002 * k + late
        timing.record(0.002 * k, start, start + work)
    s = timing.summary(missed=2)
    assert s.ticks == 5 and s.overruns == 1 and s.missed == 2  # tick 2 ended past 6 ms
    assert s.jitter_ms["max"] == pytest.approx(0.5) and s.work_ms["max"] == pytest.approx(3.0)
    assert s.period_ms["max"] == pytest.approx(2.1)  # last 4 ticks kept: 1.5, 2.0, 2.1
    assert "overruns 1" in s.table()


def test_stand_up_moves_from_the_measured_pose_to_the_stand_pose_and_starts_and_ends_at_rest():
    q0 = pose_q("lying")
    stand = StandUp(q0, duration_s=1.5, kp=60.0, kd=3.0)
    np.testing.assert_allclose(STAND_Q, pose_q("stand"))
    start, mid, end = stand.command(0.0), stand.command(0.75), stand.command(2.0)
    np.testing.assert_allclose(start.q, q0)
    np.testing.assert_allclose(mid.q, 0.5 * (q0 + STAND_Q))
    np.testing.assert_allclose(end.q, STAND_Q)
    np.testing.assert_allclose(start.dq, 0.0)
    np.testing.assert_allclose(end.dq, 0.0)
    np.testing.assert_allclose(mid.dq, 6 * 0.25 / 1.5 * (STAND_Q - q0))  # peak of the cubic
    assert (mid.kp == 60.0).all() and (mid.kd == 3.0).all() and (mid.tau == 0).all()
    assert not stand.done(1.49) and stand.done(1.5)


def test_remote_sticks_map_to_velocities_and_buttons_to_edges():
    teleop = RemoteTeleop(TeleopConfig(max_vx=0.5, max_vy=0.3, max_yaw_rate=1.0, deadband=0.1))
    ev = teleop.update(WirelessRemote.with_buttons("A", ly=1.0, lx=0.5, rx=-0.5).encode())
    assert ev.toggle and not ev.stop and not ev.rearm
    assert (ev.vx, ev.vy, ev.yaw_rate) == pytest.approx((0.5, -0.15, 0.5))
    held = teleop.update(WirelessRemote.with_buttons("A", ly=0.05).encode())
    assert not held.toggle and held.vx == 0.0  # no new edge; inside the dead band
    ev = teleop.update(WirelessRemote.with_buttons("B", "start").encode())
    assert ev.stop and ev.rearm and not ev.toggle
    cmd = teleop.command(teleop.update(WirelessRemote(ly=-0.5).encode()))
    assert cmd.vx == pytest.approx(-0.25) and cmd.gait == "trot"


def test_bad_remote_readings_are_counted_and_read_as_neutral():
    teleop = RemoteTeleop()
    for raw, message in ((WirelessRemote.with_buttons("B", ly=1.5).encode(), "ly"),
                         (bytes(39), "39 bytes")):
        ev = teleop.update(raw)
        assert (ev.vx, ev.toggle, ev.stop) == (0.0, False, False)
        assert message in teleop.last_error
    assert teleop.errors == 2


def standing(q=None, dq=None, tau=None) -> LowState:
    return LowState(
        quaternion=np.array([1.0, 0, 0, 0]), gyroscope=np.zeros(3),
        accelerometer=np.array([0, 0, 9.81]),
        q=STAND_Q.copy() if q is None else q, dq=np.zeros(12) if dq is None else dq,
        tau_est=np.zeros(12) if tau is None else tau, foot_force=np.full(4, 30.0),
    )


def pd(q=STAND_Q, kp=40.0) -> MotorCommand:
    cmd = MotorCommand.zeros()
    cmd.q[:], cmd.kp[:], cmd.kd[:] = q, kp, 2.0
    return cmd


def test_safety_layer_reports_each_check_by_its_bit():
    safety = CommandSafety(power_factor=1, position_limit=0.087)
    assert safety.check(pd(), standing(), position_protect=True) == 0
    bad = pd()
    bad.kd[3] = np.nan
    assert safety.check(bad, standing(), position_protect=True) == SAFETY_NAN
    far = pd(q=STAND_Q + 1.0)  # 40 N m/rad x 1 rad beyond every hip/thigh limit
    assert safety.check(far, standing(), position_protect=True) == SAFETY_TORQUE
    hot = standing(dq=np.full(12, 10.0), tau=np.full(12, 2.0))  # 240 W > 100 W
    codes = [safety.check(pd(), hot, position_protect=True) for _ in range(6)]
    assert codes == [0] * 5 + [SAFETY_POWER]  # the SDK trips on the 6th call
    folded = STAND_Q.copy()
    folded[2] = -2.7  # FR calf beyond -2.721 + 0.087
    fresh = CommandSafety(power_factor=1, position_limit=0.087)
    assert fresh.check(pd(q=folded), standing(q=folded), position_protect=False) == 0
    code = fresh.check(pd(q=folded), standing(q=folded), position_protect=True)
    assert code == SAFETY_POSITION and "motor 2" in fresh.last_message
    assert fresh.trips["position_protect"] == 1 and safety.trips["power_protect"] == 1


def test_watchdog_expires_after_its_timeout():
    wd = CommWatchdog(0.02)
    assert wd.expired(0.0)  # no state yet
    wd.feed(0.5)
    assert not wd.expired(0.515625) and wd.expired(0.5203125)
    assert wd.age(0.51) == pytest.approx(0.01)


def test_runner_config_file_with_a_runner_table(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text(
        '[mpc]\nhorizon = 12\n[runner]\nwatchdog_s = 0.03\npower_protect_factor = 6\n'
        '[runner.teleop]\nmax_vx = 0.4\n'
    )
    cfg = load_runner_config(path)
    assert cfg.controller.mpc.horizon == 12 and cfg.watchdog_s == 0.03
    assert cfg.power_protect_factor == 6 and cfg.teleop.max_vx == 0.4
    path.write_text("[runner]\nwatchdog = 0.03\n")
    with pytest.raises(ConfigError, match="runner.watchdog: unknown key"):
        load_runner_config(path)
    path.write_text("[runner]\npower_protect_factor = 11\n")
    with pytest.raises(ConfigError, match="power_protect_factor"):
        load_runner_config(path)
    path.write_text('state_source = "truth"\n')
    with pytest.raises(ConfigError, match="no ground truth"):
        load_runner_config(path)


def test_runner_config_defaults_are_valid():
    cfg = RunnerConfig().validate()
    assert cfg.watchdog_s == 0.020 and cfg.controller.state_source == "estimate"


def test_runner_config_real_time_and_mpc_fields_are_checked_and_loadable(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('[runner]\nmpc_execution = "sync"\nrt_priority = 20\ncpu = 1\n'
                    "gc_freeze = false\n")
    cfg = load_runner_config(path)
    assert (cfg.mpc_execution, cfg.rt_priority, cfg.cpu, cfg.gc_freeze) == ("sync", 20, 1, False)
    for bad, match in (({"mpc_execution": "fast"}, "runner.mpc_execution: 'fast'"),
                       ({"rt_priority": 100}, r"rt_priority: value 100 is outside \[0, 99\]"),
                       ({"cpu": -2}, "runner.cpu"), ({"mpc_latency_ticks": 2.5}, "latency")):
        with pytest.raises(ConfigError, match=match):
            dataclasses.replace(RunnerConfig(), **bad).validate()


def test_runner_builds_an_async_real_time_mpc_by_default_and_sync_on_request():
    # needs ControllerConfig().mpc.execution / latency_ticks (contract 3)
    cfg = RunnerConfig().controller_config()
    assert (cfg.mpc.execution, cfg.mpc.latency_ticks) == ("async", None)
    cfg = RunnerConfig(mpc_execution="sync", mpc_latency_ticks=3).controller_config()
    assert (cfg.mpc.execution, cfg.mpc.latency_ticks) == ("sync", 3)
    own = RunnerConfig(mpc_execution="config")
    assert own.controller_config() is own.controller


def test_realtime_settings_apply_fifo_and_pinning_and_restore_them(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
    monkeypatch.setattr(os, "sched_setaffinity", lambda pid, cpus: calls.append(("cpu", cpus)))
    monkeypatch.setattr(os, "sched_getscheduler", lambda pid: os.SCHED_OTHER)
    monkeypatch.setattr(os, "sched_getparam", lambda pid: os.sched_param(0))
    monkeypatch.setattr(os, "sched_setscheduler",
                        lambda pid, policy, param: calls.append((policy, param.sched_priority)))
    settings = RealtimeSettings(rt_priority=30, cpu=1)
    settings.apply()
    assert calls == [("cpu", {1}), (os.SCHED_FIFO, 30)]
    settings.restore()
    settings.restore()  # idempotent
    assert calls[2:] == [(os.SCHED_OTHER, 0), ("cpu", {0, 1})]

    def refuse(pid, policy, param):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    calls.clear()
    with pytest.raises(RealtimeSetupError, match=r"--rt-priority 30 \(runner.rt_priority\)"):
        RealtimeSettings(rt_priority=30, cpu=1).apply()
    assert calls == [("cpu", {1}), ("cpu", {0, 1})]  # the pinning was undone
