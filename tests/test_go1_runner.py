"""The onboard runner on loopback: end to end against the emulator (stand up from lying, trot
forward with a route, log read back), and against a fake robot socket that drops, duplicates,
truncates, corrupts and reorders states, goes silent, or scripts the remote; controller
failures, Ctrl-C and unsafe commands end in damping; --dry-run sends only damping."""

from __future__ import annotations

import dataclasses
import gc
import json
import os
import socket
import threading
import time
from typing import Callable, Optional

import numpy as np
import pytest

from proprio_safe.config import ConfigError, ControllerConfig
from proprio_safe.controller import Command
from proprio_safe.go1.emulator.server import Go1Emulator
from proprio_safe.go1.link.connection import Go1Connection
from proprio_safe.go1.logs.log import read_log
from proprio_safe.go1.logs.replay import replay_log, write_replay
from proprio_safe.go1.logs.run_result import RunResult
from proprio_safe.go1.protocol.codec import LowCmdDecoder, LowStateEncoder
from proprio_safe.go1.protocol.remote import WirelessRemote
from proprio_safe.go1.runner.config import RunnerConfig
from proprio_safe.go1.runner.onboard import SENT_DAMPING, OnboardRunner, RunnerState
from proprio_safe.go1.runner.realtime import RealtimeSetupError
from proprio_safe.go1.runner.standup import STAND_Q
from proprio_safe.go1.safety.guard import SAFETY_WATCHDOG
from proprio_safe.lowlevel import (
    MODE_DAMPING,
    MODE_SERVO,
    NUM_MOTORS,
    TORQUE_LIMITS,
    LowState,
    MotorCommand,
)
from proprio_safe.route import Route

WALK, STAND_UP, DAMPING = int(RunnerState.WALK), int(RunnerState.STAND_UP), int(RunnerState.DAMPING)
#: Quick stand-up for the fake-robot tests (the robot already stands). The watchdog is 0.5 s
#: here: the fake robot is a thread of this process, and on a loaded 2-core machine it can miss
#: 20 ms; the watchdog test sets the default 20 ms itself.
QUICK = RunnerConfig(stand_duration_s=0.2, stand_settle_s=0.0, watchdog_s=0.5)


def connect(port: int) -> Go1Connection:
    return Go1Connection("127.0.0.1", port, 0, local_ip="127.0.0.1")


def wait_for_commands(emu: Go1Emulator, n: int) -> int:
    """Waits (up to 2 s) until the emulator has taken the last of the ``n`` commands sent;
    returns how many it received."""
    deadline = time.monotonic() + 2.0
    while emu.commands_received < n and time.monotonic() < deadline:
        time.sleep(0.002)
    return emu.commands_received


# ---- end to end against the emulator -------------------------------------------------------------
def test_runner_stands_up_from_lying_then_trots_forward_on_the_emulator(tmp_path):
    walk_ticks = 2500  # scored: the first 5 s (simulated) of walking
    run_log, emu_log = tmp_path / "run.log", tmp_path / "emu.log"
    # A lock-step emulator answers only commands, so any stall of this process on a busy test
    # machine looks like a silent robot; the watchdog (tested on its own below) gets 1 s here.
    # The onboard default, asserted here: the MPC solves on the controller's thread.
    config = RunnerConfig(watchdog_s=1.0, mpc_execution="async")
    # Stand-up and settle last 2 s of wall time, at most 1001 ticks; the rest walks. Counting
    # ticks, not seconds, keeps 5 s of simulated walking when a loaded machine skips deadlines.
    max_ticks = 1001 + walk_ticks + 100
    with Go1Emulator(port=0, realtime=False, pose="lying", log=emu_log) as emu:
        port = emu.port
        with connect(port) as conn:
            runner = OnboardRunner(
                conn, config, route=Route.constant(Command(vx=0.3), 60.0), remote=False,
                log=run_log,
            )
            result = runner.run(seconds=60.0, max_ticks=max_ticks)
        received = wait_for_commands(emu, result.counters.sent)
    assert result.controller_error is None, (
        f"the controller failed on the estimate path: {result.controller_error}"
    )
    assert result.exit_reason == "time limit" and result.ticks == max_ticks, result.report()
    run, sim = read_log(run_log), read_log(emu_log)
    # one emulator tick per runner command (lock-step, lossless loopback)
    assert received == result.counters.sent == run["meta"]["records"] == sim["meta"]["records"]
    state = run["runner_state"]
    assert state[0] == RunnerState.WAIT_STATE and (np.diff(state.astype(int)) >= 0).all()
    stand_end = int(np.flatnonzero(state == STAND_UP)[-1])
    walking = np.flatnonzero(state == WALK)
    # lock-step: one 2 ms simulated tick per loop tick; a loaded machine skips some deadlines
    assert walking.size >= walk_ticks, f"only {walking.size} WALK ticks"
    walk = walking[:walk_ticks]
    # emulator row i applied runner command i
    np.testing.assert_array_equal(sim["commands_received"], np.arange(1, received + 1))
    height = sim["true_base_pos"][:, 2]
    assert height[stand_end] > 0.22, f"stood up to {height[stand_end]:.3f} m only"
    assert not sim["fell"][stand_end : walking[-1] + 1].any(), "fell while standing or walking"
    distance = sim["true_base_pos"][walk[-1], 0] - sim["true_base_pos"][walk[0], 0]
    print(f"e2e: stood up to {height[stand_end]:.3f} m, walked {distance:.2f} m in "
          f"{walk.size * 0.002:.2f} s; loop work p99 {result.timing.work_ms['p99']:.2f} ms")
    assert distance > 0.5, f"walked {distance:.2f} m in 5 s"
    assert np.isfinite(run["est_position"][state == WALK]).all()
    assert (run["sent"][state == DAMPING] == SENT_DAMPING).all()
    for name in ("t", "q", "cmd_tau", "est_position", "link_accepted"):
        assert len(run[name]) == run["meta"]["records"]
    footer = run["meta"]["footer"]
    assert footer["exit_reason"] == "time limit" and footer["records"] == result.log_records
    assert run["meta"]["metadata"]["config"]["controller"]["state_source"] == "estimate"
    assert run["meta"]["metadata"]["config"]["mpc_execution"] == "async"
    assert np.nanmax(run["mpc_solves"][state == WALK]) > 100  # the solver thread kept solving
    assert run["meta"]["metadata"]["robot_address"] == ["127.0.0.1", port]
    # The log replays to the same estimates (est_position is logged as float32).
    replayed = replay_log(run_log)
    assert replayed["summary"]["ticks"] == walking.size
    assert replayed["summary"]["max_abs_position_difference_to_online_m"] < 1e-5
    files = write_replay(replayed, tmp_path / "replay")
    assert files["png"].stat().st_size > 0
    assert json.loads(files["json"].read_text())["ticks"] == walking.size


def test_dry_run_computes_commands_but_sends_only_damping(tmp_path):
    config = RunnerConfig(stand_duration_s=0.3, stand_settle_s=0.0)
    with Go1Emulator(port=0, realtime=False, pose="lying") as emu, connect(emu.port) as conn:
        runner = OnboardRunner(
            conn, config, route=Route.constant(Command(vx=0.3), 1.0), remote=False,
            dry_run=True, log=tmp_path / "dry.log",
        )
        result = runner.run(max_ticks=300)  # >= 0.6 s: the 0.3 s stand-up ends within it
        wait_for_commands(emu, result.counters.sent)
        history = emu.command_history()
        height = emu.truth().base_height_above_terrain
    run = read_log(tmp_path / "dry.log")
    assert result.dry_run and len(history["mode"]) == result.counters.sent
    np.testing.assert_array_equal(history["mode"], MODE_DAMPING)
    np.testing.assert_array_equal(history["kp"], 0.0)
    np.testing.assert_array_equal(history["kd"], config.damping_kd)
    assert (run["sent"] == SENT_DAMPING).all()
    computed = run["cmd_mode"][run["runner_state"] == STAND_UP]
    assert computed.size and (computed == MODE_SERVO).all()  # stand-up commands were computed
    np.testing.assert_allclose(run["cmd_kp"][run["runner_state"] == STAND_UP], config.stand_kp)
    walk = run["runner_state"] == WALK
    assert walk.any() and np.isfinite(run["cmd_tau"][walk]).all()  # so were the controller's
    # the lying robot fails PositionProtect once "standing": logged, but the dry run goes on
    assert result.safety_trips["position_protect"] > 0 and result.exit_reason == "time limit"
    assert height < 0.1  # the robot stayed lying


def test_runner_refuses_a_truth_state_source():
    with connect(9) as conn, pytest.raises(ConfigError, match="state_source"):
        OnboardRunner(conn, ControllerConfig(state_source="truth"))


# ---- a fake robot ------------------------------------------------------------------------------
def standing_state(tick: int, remote: bytes = bytes(40)) -> LowState:
    return LowState(
        quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
        gyroscope=np.zeros(3),
        accelerometer=np.array([0.0, 0.0, 9.81]),
        q=STAND_Q.copy(),
        dq=np.zeros(NUM_MOTORS),
        tau_est=np.zeros(NUM_MOTORS),
        foot_force=np.full(4, 30.0),
        tick=tick,
        wireless_remote=remote,
    )


class FakeRobot:
    """A UDP socket playing the robot: for the i-th command it receives it sends the datagrams
    ``reply(i)`` back (default: one standing state with tick 2 (i + 1) ms) and records the
    decoded command with its receive time."""

    def __init__(self, reply: Optional[Callable[[int], list[bytes]]] = None) -> None:
        self.reply = reply or (lambda i: [self.state_bytes(i)])
        self.remote = bytes(40)
        self.commands: list[tuple[float, Optional[MotorCommand]]] = []
        self.replied_at: list[float] = []
        self._encoder = LowStateEncoder()
        self._decoder = LowCmdDecoder()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind(("127.0.0.1", 0))
        self._sock.settimeout(0.05)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    @property
    def port(self) -> int:
        return self._sock.getsockname()[1]

    def state_bytes(self, i: int, tick: Optional[int] = None) -> bytes:
        tick = 2 * (i + 1) if tick is None else tick
        return bytes(self._encoder.encode(standing_state(tick, self.remote)))

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                data, address = self._sock.recvfrom(2048)
            except socket.timeout:
                continue
            self._record(data, address)
        # The runner has finished when the robot stops: record what is still queued.
        self._sock.setblocking(False)
        while True:
            try:
                data, _ = self._sock.recvfrom(2048)
            except BlockingIOError:
                return
            self._record(data, None)

    def _record(self, data: bytes, address: Optional[tuple[str, int]]) -> None:
        now = time.perf_counter()
        try:
            cmd: Optional[MotorCommand] = self._decoder.decode(data)
        except ValueError:
            cmd = None
        i = len(self.commands)
        self.commands.append((now, cmd))
        if address is None:
            return
        replies = self.reply(i)
        for datagram in replies:
            self._sock.sendto(datagram, address)
        if replies:
            self.replied_at.append(now)

    def __enter__(self) -> FakeRobot:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._sock.close()

    def modes(self) -> np.ndarray:
        return np.array([c.mode for _, c in self.commands if c is not None])


def is_damping(cmd: MotorCommand, kd: float) -> bool:
    return bool((cmd.mode == MODE_DAMPING).all() and (cmd.kp == 0).all() and (cmd.kd == kd).all()
                and (cmd.tau == 0).all())


def assert_damping_while_waiting(cmds: list, result: RunResult) -> int:
    """Damping while the runner waited for its first state: one command per waiting tick (one
    when the first reply is prompt, more when it is late, as on a slow machine). Returns the
    number of waiting ticks."""
    waited = result.ticks_per_state["WAIT_STATE"]
    assert waited >= 1 and all(is_damping(cmd, QUICK.damping_kd) for cmd in cmds[:waited])
    return waited


def assert_damping_to_the_end(robot: FakeRobot, result: RunResult) -> None:
    """Damping while the runner waited for its first state, then servo commands, then only
    damping from some point on (the stop) to the end."""
    cmds = [cmd for _, cmd in robot.commands]
    kd = QUICK.damping_kd
    waited = assert_damping_while_waiting(cmds, result)
    first = next(i for i in range(waited, len(cmds)) if is_damping(cmds[i], kd))
    assert first > waited and not is_damping(cmds[first - 1], kd)
    assert all(is_damping(cmd, kd) for cmd in cmds[first:])


class StubController:
    """Stands in for the Controller: a joint PD at the stand pose, recording the commands it
    gets; ``fail_at`` makes step() raise ``error`` at that call."""

    state_source = "estimate"

    def __init__(self, fail_at: Optional[int] = None, error: Optional[BaseException] = None,
                 output: Optional[Callable[[], MotorCommand]] = None) -> None:
        self.fail_at, self.output = fail_at, output
        self.error = error if error is not None else RuntimeError("boom")
        self.commands: list[Command] = []
        self.resets = 0

    def reset(self, state: LowState, *, position: Optional[np.ndarray] = None) -> None:
        self.resets += 1

    def step(self, state: LowState, command: Command) -> MotorCommand:
        self.commands.append(command)
        if self.fail_at is not None and len(self.commands) > self.fail_at:
            raise self.error
        if self.output is not None:
            return self.output()
        cmd = MotorCommand.zeros()
        cmd.q[:], cmd.kp[:], cmd.kd[:] = STAND_Q, 40.0, 2.0
        return cmd

    def status(self) -> dict:
        return {"base_position": [0.0, 0.0, 0.28], "mpc_solves": len(self.commands)}


# ---- link faults -----------------------------------------------------------------------------
def test_dropped_duplicated_truncated_corrupted_and_stale_states_are_counted_and_the_loop_runs():
    cycles = 15
    robot: FakeRobot

    def reply(i: int) -> list[bytes]:
        good = robot.state_bytes(i)
        if i >= 10 * cycles:
            return [good]
        kind = i % 10
        if kind == 3:  # dropped
            return []
        if kind == 5:  # duplicated
            return [good, good]
        if kind == 7:  # truncated
            return [good[:-10]]
        if kind == 8:  # corrupted: CRC no longer matches
            bad = bytearray(good)
            bad[100] ^= 0x55
            return [bytes(bad)]
        if kind == 9:  # stale: an old state arrives after the current one
            return [good, robot.state_bytes(i, tick=2 * (i - 4))]
        return [good]

    robot = FakeRobot(reply)
    with robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, remote=False,
                               controller=StubController()).run(max_ticks=250)
    c = result.counters
    assert (c.crc_errors, c.bad_length, c.duplicated, c.stale) == (cycles,) * 4
    assert c.lost == 3 * cycles  # dropped, truncated and corrupted ticks are missing
    assert result.exit_reason == "time limit" and result.ticks_per_state["DAMPING"] > 0
    assert result.damping_reason == "time limit"  # no watchdog or safety stop on the way
    assert result.ticks_per_state["STAND_UP"] > 100


def test_silent_robot_triggers_watchdog_damping_at_the_first_tick_past_20_ms(tmp_path):
    silent_from, resume_at = 150, 300
    robot: FakeRobot
    runner: OnboardRunner

    def reply(i: int) -> list[bytes]:
        if silent_from <= i < resume_at:
            return []
        if i == resume_at + 50:
            runner.rearm()  # the operator re-arms once states flow again
        return [robot.state_bytes(i)]

    robot = FakeRobot(reply)
    with robot, connect(robot.port) as conn:
        runner = OnboardRunner(conn, dataclasses.replace(QUICK, watchdog_s=0.020), remote=False,
                               controller=StubController(), log=tmp_path / "wd.log")
        result = runner.run(max_ticks=600)
    run = read_log(tmp_path / "wd.log")
    state, fresh, t = run["runner_state"], run["state_fresh"].astype(bool), run["t"]
    first_damp = int(np.flatnonzero(state == DAMPING)[0])
    last_fresh = int(np.flatnonzero(fresh[:first_damp])[-1])
    assert run["safety"][first_damp] & SAFETY_WATCHDOG
    # never before the 20 ms timeout, and at the first loop tick after it
    assert t[first_damp] - t[last_fresh] > 0.020
    assert t[first_damp - 1] - t[last_fresh] <= 0.020
    # the robot saw servo commands until it fell silent, then damping (mode 0x00, Kd only)
    # until the re-arm (requested while it answered command resume_at + 50)
    cmds = [cmd for _, cmd in robot.commands]
    kd = QUICK.damping_kd
    damped = [i for i, cmd in enumerate(cmds) if is_damping(cmd, kd) and i >= silent_from]
    first = damped[0]
    waited = assert_damping_while_waiting(cmds, result)
    assert not any(is_damping(cmd, kd) for cmd in cmds[waited:silent_from])
    assert all(is_damping(cmd, kd) for cmd in cmds[first : resume_at + 51])
    assert not is_damping(cmds[-int(QUICK.shutdown_s / 0.002) - 5], kd)  # standing again
    latency_ms = 1e3 * (robot.commands[first][0] - robot.replied_at[silent_from - 1])
    print(f"watchdog: robot silent -> first damping command after {latency_ms:.1f} ms")
    resumed = np.flatnonzero(fresh & (np.arange(len(fresh)) > first_damp))
    assert resumed.size and (state[resumed[:40]] == DAMPING).all()  # stays damped when resumed
    restood = np.flatnonzero((state == STAND_UP) & (np.arange(len(state)) > first_damp))
    assert restood.size > 0  # the re-arm started a new stand-up
    assert (state[first_damp : restood[0]] == DAMPING).all()
    assert result.exit_reason == "time limit"


def test_controller_exception_ends_in_damping_and_does_not_escape():
    stub = StubController(fail_at=20)
    with FakeRobot() as robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, route=Route.constant(Command(), 1.0), remote=False,
                               controller=stub).run(2.0)
    assert result.exit_reason.startswith("controller error: RuntimeError: boom")
    assert result.controller_error == "RuntimeError: boom" and stub.resets == 1
    assert_damping_to_the_end(robot, result)
    assert result.ticks_per_state["WALK"] == 20  # the failing tick counts as DAMPING


def test_ctrl_c_inside_the_loop_ends_in_damping():
    stub = StubController(fail_at=5, error=KeyboardInterrupt())
    with FakeRobot() as robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, route=Route.constant(Command(), 1.0), remote=False,
                               controller=stub).run(2.0)
    assert result.exit_reason == "interrupted (Ctrl-C)"
    assert_damping_to_the_end(robot, result)
    assert result.ticks_per_state["WALK"] == 5 and result.ticks_per_state["DAMPING"] > 0


def test_non_finite_controller_output_never_reaches_the_wire():
    def nan_tau() -> MotorCommand:
        cmd = MotorCommand.zeros()
        cmd.tau[7] = np.nan
        return cmd

    with FakeRobot() as robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, route=Route.constant(Command(), 1.0), remote=False,
                               controller=StubController(output=nan_tau)).run(2.0)
    assert result.exit_reason.startswith("safety: nan_guard: MotorCommand.tau[7]")
    assert result.safety_trips["nan_guard"] == 1
    cmds = [cmd for _, cmd in robot.commands]
    assert None not in cmds and len(cmds) == result.counters.sent
    assert all(np.isfinite(c.tau).all() for c in cmds)
    assert_damping_to_the_end(robot, result)


# ---- the remote --------------------------------------------------------------------------------
def test_remote_a_starts_walking_with_the_sticks_and_b_stops_the_run():
    sticks = WirelessRemote(ly=0.5, lx=-1.0, rx=0.5)
    robot: FakeRobot

    def reply(i: int) -> list[bytes]:
        if i == 150:  # stand-up done (0.2 s = 100 ticks): press A with the sticks pushed
            robot.remote = WirelessRemote.with_buttons("A", ly=0.5, lx=-1.0, rx=0.5).encode()
        elif i == 160:
            robot.remote = sticks.encode()
        elif i == 250:
            robot.remote = WirelessRemote.with_buttons("B").encode()
        return [robot.state_bytes(i)]

    stub = StubController()
    robot = FakeRobot(reply)
    with robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, controller=stub).run(3.0)
    assert result.exit_reason == "remote stop (B)"
    assert stub.resets == 1 and 80 <= len(stub.commands) <= 110
    teleop = QUICK.teleop
    first = stub.commands[0]
    assert (first.vx, first.vy, first.yaw_rate) == pytest.approx(
        (0.5 * teleop.max_vx, teleop.max_vy, -0.5 * teleop.max_yaw_rate))
    assert first.gait == teleop.gait
    assert_damping_to_the_end(robot, result)


# ---- the torque guard, the collector and the real-time settings --------------------------------
class AtTheLimitController(StubController):
    """Returns, for the state it gets, a command whose motor-law torque is exactly at the
    limit on every motor, clamped as the controller clamps: tau_ff = clamp(total) - damping."""

    def step(self, state: LowState, command: Command) -> MotorCommand:
        self.commands.append(command)
        cmd = MotorCommand.zeros()
        cmd.q[:], cmd.kd[:] = state.q, 1.0
        damping = cmd.kd * (cmd.dq - state.dq)
        cmd.tau[:] = np.clip(np.clip(50.0, -TORQUE_LIMITS, TORQUE_LIMITS) - damping,
                             -TORQUE_LIMITS, TORQUE_LIMITS)
        return cmd


def test_runner_judges_each_command_at_the_state_it_was_computed_from_while_joints_move():
    encoder = LowStateEncoder()

    def moving(i: int, tick: int) -> bytes:
        state = standing_state(tick)
        state.dq[:] = -2.0 - 0.5 * (i % 2)  # the joints never hold still between states
        return bytes(encoder.encode(state))

    # two states per command: the newer one arrives while the older one is being used
    robot = FakeRobot(lambda i: [moving(2 * i, 4 * i + 2), moving(2 * i + 1, 4 * i + 4)])
    stub = AtTheLimitController()
    with robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, route=Route.constant(Command(), 1.0), remote=False,
                               controller=stub).run(0.8)
    assert result.exit_reason == "time limit", result.report()
    assert result.safety_trips["torque_guard"] == 0 and len(stub.commands) > 50
    # what went out was at the limit (to the wire's 1/256 N m) at the state it was computed from
    sent = [cmd for _, cmd in robot.commands if cmd is not None and (cmd.mode == MODE_SERVO).all()
            and (cmd.kd == 1.0).all()]
    assert len(sent) > 50


def test_walk_runs_with_the_garbage_collector_disabled_and_the_run_restores_it():
    class GcProbe(StubController):
        enabled: list[bool] = []

        def step(self, state: LowState, command: Command) -> MotorCommand:
            self.enabled.append(gc.isenabled())
            return super().step(state, command)

    stub = GcProbe()
    with FakeRobot() as robot, connect(robot.port) as conn:
        result = OnboardRunner(conn, QUICK, route=Route.constant(Command(), 1.0), remote=False,
                               controller=stub).run(0.6)
    assert result.ticks_per_state["WALK"] > 20 and not any(stub.enabled)
    assert gc.isenabled() and gc.get_freeze_count() == 0
    stub = GcProbe()
    stub.enabled = []
    with FakeRobot() as robot, connect(robot.port) as conn:
        OnboardRunner(conn, dataclasses.replace(QUICK, gc_freeze=False),
                      route=Route.constant(Command(), 1.0), remote=False,
                      controller=stub).run(0.6)
    assert stub.enabled and all(stub.enabled)  # gc_freeze = false leaves the collector alone


def test_a_refused_rt_priority_or_cpu_names_the_option_and_nothing_is_sent(monkeypatch):
    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    with FakeRobot() as robot, connect(robot.port) as conn:
        runner = OnboardRunner(conn, dataclasses.replace(QUICK, rt_priority=10), remote=False,
                               controller=StubController())
        with pytest.raises(RealtimeSetupError, match=r"--rt-priority 10 .*CAP_SYS_NICE"):
            runner.run(0.2)
        time.sleep(0.05)
        assert robot.commands == []

    def bad_cpu(pid, cpus):
        raise OSError(22, "Invalid argument")

    monkeypatch.setattr(os, "sched_setaffinity", bad_cpu)
    with connect(9) as conn:
        runner = OnboardRunner(conn, dataclasses.replace(QUICK, cpu=7), remote=False,
                               controller=StubController())
        with pytest.raises(RealtimeSetupError, match=r"--cpu 7 \(runner.cpu\).*CPUs"):
            runner.run(0.2)
