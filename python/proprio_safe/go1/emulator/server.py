"""A MuJoCo-backed Go1 that speaks the robot side of the low-level UDP protocol.

:class:`Go1Emulator` runs :class:`~proprio_safe.sim.Go1Sim` in a background thread behind a
:class:`~proprio_safe.go1.link.connection.RobotSideConnection`. Any client that talks to a real Go1
(the official SDK, :class:`~proprio_safe.go1.link.connection.Go1Connection`) can talk to it:

* it receives LowCmd datagrams, checks them (length, head, CRC, values, motor modes) and applies
  the newest valid one with the Go1 motor law at every physics substep (as ``Go1Sim.step``);
* it answers the address the newest valid command came from with a LowState per control tick
  (IMU, encoders, tauEst, foot force, tick in ms, and the wireless-remote bytes set by
  :meth:`Go1Emulator.set_remote`);
* with ``realtime=True`` it steps at ``rate_hz`` on the wall clock, holding the last command;
  before the first command, and when no valid command arrived for ``command_timeout_s``, it
  applies damping (mode 0x00, ``damping_kd``), which is this emulator's choice for a robot
  without a controller, not a documented Go1 behaviour;
* with ``realtime=False`` (lock-step) it advances exactly one control tick per valid command
  and replies once, so a test is independent of the machine's speed.

Ground truth (:meth:`Go1Emulator.truth`, :meth:`Go1Emulator.fell`) is for scoring only and is
never sent on the wire.
"""

from __future__ import annotations

import logging
import math
import os
import select
import threading
import time
from typing import Any, Optional, Union

import numpy as np

from ...lowlevel import MODE_DAMPING, LowState, MotorCommand
from ...sim import Go1Sim
from ...sim.scene import Scene
from ...sim.sensors import SensorConfig
from ...sim.truth import GroundTruth
from ..link.connection import LinkCounters, RobotSideConnection
from ..link.rate import FixedRateClock, LoopTiming, TimingSummary
from ..logs.log import LogWriter
from ..logs.records import EMULATOR_RECORD, fill_motor_command, fill_state
from ..protocol.remote import WirelessRemote
from ..runner.realtime import RealtimeSettings
from .command_history import CommandHistory

_log = logging.getLogger(__name__)

#: command_source values in the emulator log and :attr:`Go1Emulator.command_source`.
SOURCE_IDLE = 0  # no command received yet: damping
SOURCE_COMMAND = 1  # the newest valid command
SOURCE_TIMEOUT = 2  # the newest command is older than command_timeout_s: damping

_PHYSICS_DT = 0.001
_LOCKSTEP_POLL_S = 0.05  # how often the lock-step thread checks for stop()
_MAX_DRAIN = 256  # datagrams read per realtime tick at most


def _damping(kd: float) -> MotorCommand:
    cmd = MotorCommand.damping(kd)
    cmd.mode[:] = MODE_DAMPING
    return cmd


class Go1Emulator:
    """A simulated Go1 on a local UDP port (robot side of the protocol).

    Args:
        scene: built-in scene name, TOML scene file or :class:`~proprio_safe.sim.scene.Scene`.
        port: UDP port to serve (8007 as the robot; 0 picks a free one, see :attr:`port`).
        host: address to bind (default loopback).
        seed: seed of the simulator's sensor noise.
        pose: start pose, ``"lying"`` (default, as a robot that was just switched on) or
            ``"stand"``.
        rate_hz: control ticks (LowStates) per second; ``1 / rate_hz`` must be a whole multiple
            of the 1 ms physics step.
        realtime: step on the wall clock (True) or one tick per received command (False).
        command_timeout_s: realtime only: after this long without a valid command, damping.
        damping_kd: damping gain when no command applies, N m s/rad.
        sensors: sensor model (default :class:`~proprio_safe.sim.sensors.SensorConfig`).
        model_path: another Go1 MJCF with the standard names.
        log: optional log file (:data:`~proprio_safe.go1.logs.records.EMULATOR_RECORD` records).
        history_size: received commands kept for :meth:`command_history`.
        rt_priority: realtime only: SCHED_FIFO priority of the emulator thread (0: normal).
        cpu: realtime only: pin the emulator thread to this CPU (-1: no pinning). A refusal
            stops the thread with :class:`~proprio_safe.go1.runner.realtime.RealtimeSetupError` in
            :attr:`error`.
    """

    def __init__(
        self,
        scene: Union[str, os.PathLike, Scene] = "flat",
        port: int = 8007,
        host: str = "127.0.0.1",
        seed: int = 0,
        pose: str = "lying",
        rate_hz: float = 500,
        *,
        realtime: bool = True,
        command_timeout_s: float = 0.1,
        damping_kd: float = 1.0,
        sensors: Optional[SensorConfig] = None,
        model_path: Union[str, os.PathLike, None] = None,
        log: Union[str, os.PathLike, None] = None,
        history_size: int = 15000,
        rt_priority: int = 0,
        cpu: int = -1,
    ) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz: {rate_hz!r} (expected a finite rate > 0 in Hz)")
        if not (math.isfinite(command_timeout_s) and command_timeout_s > 0):
            raise ValueError(f"command_timeout_s: {command_timeout_s!r} (expected > 0 s)")
        if not (math.isfinite(damping_kd) and damping_kd >= 0):
            raise ValueError(f"damping_kd: {damping_kd!r} (expected >= 0 N m s/rad)")
        self._sim = Go1Sim(
            scene, model_path=model_path, seed=seed, sensors=sensors,
            control_dt=1.0 / rate_hz, physics_dt=_PHYSICS_DT,
        )
        self._state: LowState = self._sim.reset(pose=pose)
        self._rate_hz = float(rate_hz)
        self._realtime = bool(realtime)
        self._timeout = float(command_timeout_s)
        self._damping = _damping(damping_kd)
        # one datagram per recv_latest call, so that every valid command is counted and recorded
        self._conn = RobotSideConnection(port, local_ip=host, max_drain=1)
        self._address = self._conn.local_address  # kept: still known after stop()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._history = CommandHistory(history_size)
        self._realtime_settings = RealtimeSettings(rt_priority, cpu)
        self._timing = LoopTiming(1.0 / rate_hz)
        self._clock: Optional[FixedRateClock] = None
        self._log_path = None if log is None else os.fspath(log)
        self._log: Optional[LogWriter] = None
        self._t0 = 0.0
        self._last_cmd: Optional[MotorCommand] = None
        self._last_cmd_time = -math.inf
        self.commands_received = 0
        self.commands_rejected = 0
        self.states_sent = 0
        self.sim_ticks = 0
        self.command_source = SOURCE_IDLE
        self.error: Optional[BaseException] = None
        self._metadata = {
            "scene": self._sim.scene.name,
            "seed": seed,
            "pose": pose,
            "rate_hz": self._rate_hz,
            "realtime": self._realtime,
            "command_timeout_s": self._timeout,
            "damping_kd": float(damping_kd),
        }

    # ---- lifecycle ----------------------------------------------------------------------------
    def start(self) -> Go1Emulator:
        """Starts the background thread; returns self."""
        if self._thread is not None:
            raise RuntimeError("Go1Emulator: already started")
        if self._log_path is not None:
            self._log = LogWriter(
                self._log_path, EMULATOR_RECORD, kind="emulator",
                metadata={**self._metadata, "port": self.port},
            )
        self._t0 = time.perf_counter()
        target = self._run_realtime if self._realtime else self._run_lockstep
        self._thread = threading.Thread(target=self._guarded(target), name="go1-emulator",
                                        daemon=True)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stops the thread, closes the socket and the log. Idempotent. An error that stopped
        the thread early is in :attr:`error`."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._conn.close()
        if self._log is not None:
            self._log.close({"sim_ticks": self.sim_ticks, "error": repr(self.error)})
            self._log = None

    def __enter__(self) -> Go1Emulator:
        return self.start()

    def __exit__(self, exc_type: Any, *exc: object) -> None:
        self.stop()
        if exc_type is None and self.error is not None:
            raise RuntimeError(f"Go1Emulator stopped on an error: {self.error!r}") from self.error

    @property
    def running(self) -> bool:
        """True while the thread runs."""
        return self._thread is not None and self._thread.is_alive()

    def _guarded(self, target: Any) -> Any:
        def run() -> None:
            try:
                target()
            except Exception as exc:  # reported through .error; the thread ends
                self.error = exc
                _log.exception("Go1Emulator thread stopped")

        return run

    # ---- the loops ----------------------------------------------------------------------------
    def _run_realtime(self) -> None:
        self._realtime_settings.apply()  # this thread only
        self._clock = clock = FixedRateClock(1.0 / self._rate_hz)
        clock.start()
        while not self._stop.is_set():
            scheduled, now = clock.wait()
            self._receive(now)
            self._tick(self._select_command(now), now)
            self._timing.record(scheduled, now, time.perf_counter())

    def _run_lockstep(self) -> None:
        fd = self._conn.fileno()
        while not self._stop.is_set():
            readable, _, _ = select.select([fd], [], [], _LOCKSTEP_POLL_S)
            if not readable:
                continue
            now = time.perf_counter()
            if self._receive(now):
                self._tick(self._select_command(now), now)

    def _receive(self, now: float) -> bool:
        """Reads queued datagrams (realtime: up to _MAX_DRAIN, lock-step: one); True if a valid
        command arrived."""
        got = False
        for _ in range(_MAX_DRAIN):
            before = self._conn.counters.received
            cmd = self._conn.recv_latest()
            if cmd is None:
                if self._conn.counters.received == before or not self._realtime:
                    return got  # the socket is empty (or lock-step read its one datagram)
                continue  # a rejected datagram; more may be queued
            # The decoder already rejected (and counted) what MotorCommand.validate forbids:
            # non-finite values, negative gains, modes other than servo and damping.
            self.commands_received += 1
            self._last_cmd, self._last_cmd_time = cmd, now
            self._history.append(self._sim.time, cmd)
            got = True
            if not self._realtime:
                return got  # lock-step: one datagram per tick
        return got

    def _select_command(self, now: float) -> MotorCommand:
        if self._last_cmd is None:
            self.command_source = SOURCE_IDLE
            return self._damping
        if self._realtime and now - self._last_cmd_time > self._timeout:
            self.command_source = SOURCE_TIMEOUT
            return self._damping
        self.command_source = SOURCE_COMMAND
        return self._last_cmd

    def _tick(self, cmd: MotorCommand, now: float) -> None:
        with self._lock:
            self._state = state = self._sim.step(cmd)
            self.sim_ticks += 1
        if self._conn.send_state(state):
            self.states_sent += 1
        if self._log is not None:
            self._write_log(cmd, state, now)

    def _write_log(self, cmd: MotorCommand, state: LowState, now: float) -> None:
        assert self._log is not None
        row = self._log.next_record()
        row["t"] = now - self._t0
        row["sim_time"] = self._sim.time
        row["command_source"] = self.command_source
        row["commands_received"] = self.commands_received
        fill_motor_command(row, cmd)
        fill_state(row, state)
        with self._lock:
            truth = self._sim.truth()
            fell = self._sim.fell()
        row["true_base_pos"] = truth.base_pos
        row["true_base_quat"] = truth.base_quat
        row["true_base_lin_vel_world"] = truth.base_lin_vel_world
        row["fell"] = fell
        self._log.commit()

    # ---- inputs and reports -------------------------------------------------------------------
    @property
    def port(self) -> int:
        """The UDP port served."""
        return self._address[1]

    @property
    def address(self) -> tuple[str, int]:
        """(host, port) served."""
        return self._address

    @property
    def peer(self) -> Optional[tuple[str, int]]:
        """Where states go: the address of the newest valid command, or None."""
        return self._conn.peer

    @property
    def counters(self) -> LinkCounters:
        """Datagram counters of the robot-side socket (sent = states sent)."""
        return self._conn.counters

    @property
    def last_command(self) -> Optional[MotorCommand]:
        """A copy of the newest valid command, or None."""
        cmd = self._last_cmd
        return None if cmd is None else cmd.copy()

    @property
    def history_length(self) -> int:
        """Commands held in :meth:`command_history`."""
        return len(self._history)

    def command_history(self) -> dict[str, np.ndarray]:
        """The received valid commands, oldest first: ``time`` (simulation time of receipt, s),
        ``mode``, ``tau``, ``q``, ``dq``, ``kp``, ``kd`` (each (n, 12))."""
        return self._history.arrays()

    def set_remote(self, remote: WirelessRemote) -> None:
        """Sets the wireless-remote reading reported in every following LowState."""
        self._sim.wireless_remote = remote.encode()

    @property
    def sim_time(self) -> float:
        """Simulated time, s."""
        return self._sim.time

    @property
    def latest_state(self) -> LowState:
        """A copy of the newest LowState (also before any was sent)."""
        with self._lock:
            return self._state.copy()

    def truth(self) -> GroundTruth:
        """Ground truth now (for scoring; never sent)."""
        with self._lock:
            return self._sim.truth()

    def fell(self) -> bool:
        """Whether the simulated robot has fallen now (see ``Go1Sim.fell``)."""
        with self._lock:
            return self._sim.fell()

    def timing(self) -> TimingSummary:
        """Loop timing of the realtime thread (empty in lock-step mode)."""
        return self._timing.summary(self._clock.missed if self._clock else 0)
