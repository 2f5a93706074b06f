"""The onboard runner: a 500 Hz loop that stands a Go1 up and walks it, behind a safety layer.

States (:class:`RunnerState`)::

    WAIT_STATE --first valid LowState--> STAND_UP --A / route--> WALK
        any state --B, safety trip, controller error, Ctrl-C, end--> DAMPING (final, run ends)
        STAND_UP/WALK --no valid LowState for watchdog_s--> DAMPING (held; re-armed by
                                                    start / rearm() into STAND_UP)

* WAIT_STATE sends damping, so that the robot learns where to send its states.
* STAND_UP interpolates the joint targets from the measured pose to the stand pose over
  ``stand_duration_s`` with joint PD (``stand_kp``, ``stand_kd``;
  :mod:`proprio_safe.go1.runner.standup`), then holds it. With a route, WALK starts
  ``stand_settle_s`` after the interpolation; with the remote, at ``A``.
* WALK runs the :class:`~proprio_safe.controller.Controller` (state source "estimate": the
  robot path never has ground truth) on commands from the route or the remote sticks
  (:mod:`.teleop`); ``A`` toggles between walking and standing (gait "stand").
* DAMPING sends mode 0x00 with Kd only on every motor.

Every command that is not damping passes :class:`~proprio_safe.go1.safety.guard.CommandSafety`; a
failure ends the run in damping (in ``dry_run`` it is only logged, since nothing but damping
is sent anyway). The loop runs on an absolute ``perf_counter`` schedule
(:class:`~proprio_safe.go1.link.rate.FixedRateClock`); timing statistics are in the result. However
the loop ends (duration, B, Ctrl-C, any exception), damping is sent for ``shutdown_s``.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import os
import socket
import threading
import time
from typing import Any, Mapping, Optional, Protocol, Union

import numpy as np

from ...config import ControllerConfig
from ...controller import GAITS, Command, Controller
from ...lowlevel import MODE_DAMPING, LowState, MotorCommand
from ...route import Route
from ..link.connection import LinkCounters
from ..link.rate import FixedRateClock, LoopTiming
from ..logs.log import LogWriter
from ..logs.records import RUNNER_RECORD, RunnerState
from ..logs.run_result import RunResult
from ..logs.runner_row import RunnerRow
from ..protocol.wire import BadValueError
from ..safety.guard import (
    SAFETY_CONTROLLER,
    SAFETY_ENCODE,
    SAFETY_WATCHDOG,
    CommandSafety,
    CommWatchdog,
    safety_names,
)
from .config import RunnerConfig
from .realtime import RealtimeSettings
from .standup import StandUp
from .teleop import RemoteEvents, RemoteTeleop

_log = logging.getLogger(__name__)

#: Control period, s: the controller's tick (the Go1 SDK's dt).
CONTROL_DT = 0.002

#: ``sent`` values in the runner log.
SENT_COMMAND = 1  # the computed command went out
SENT_DAMPING = 2  # the damping command went out

_GAIT_INDEX = {gait: i for i, gait in enumerate(GAITS)}
# The states as module constants: the tick compares them by identity (members are singletons).
_WAIT_STATE, _STAND_UP, _WALK, _DAMPING = (
    RunnerState.WAIT_STATE, RunnerState.STAND_UP, RunnerState.WALK, RunnerState.DAMPING
)


class Link(Protocol):
    """What the runner needs of a connection (:class:`~proprio_safe.go1.Go1Connection`)."""

    counters: LinkCounters

    def recv_latest(self) -> Optional[LowState]: ...

    def send(self, cmd: MotorCommand) -> bool: ...

    def fileno(self) -> int: ...


class StepController(Protocol):
    """What the runner needs of a controller (:class:`~proprio_safe.controller.Controller`)."""

    @property
    def state_source(self) -> str: ...

    def reset(self, state: LowState, *, position: Optional[np.ndarray] = None) -> None: ...

    def step(self, state: LowState, command: Command) -> MotorCommand: ...

    def status(self) -> Any: ...


def _peer_of(link: Link) -> Optional[list[Any]]:
    """The address the link's socket is connected to, or None (duplicates the descriptor)."""
    try:
        with socket.fromfd(link.fileno(), socket.AF_INET, socket.SOCK_DGRAM) as s:
            return list(s.getpeername())
    except (OSError, AttributeError, ValueError):
        return None


class OnboardRunner:
    """The fixed-rate onboard loop (see the module docs).

    Args:
        connection: the link to the robot (:class:`~proprio_safe.go1.Go1Connection`).
        config: a :class:`~proprio_safe.go1.runner.config.RunnerConfig`, or a controller
            configuration (runner defaults), or None (all defaults).
        route: timed commands for WALK (the remote sticks and A are then ignored; B still
            stops). Route time starts when WALK starts.
        remote: read the wireless remote (sticks, A, B, start); False ignores it entirely.
        dry_run: compute and log everything but send only damping.
        log: a log file path (:data:`~proprio_safe.go1.logs.records.RUNNER_RECORD` records), or
            None.
        controller: the controller to run (default: a new
            :class:`~proprio_safe.controller.Controller` of ``config.controller_config()``:
            the controller configuration with the runner's ``mpc_execution``, by default an
            asynchronous MPC that the loop never waits for).
        metadata: extra entries for the log header (robot address, operator notes, ...).
    """

    def __init__(
        self,
        connection: Link,
        config: Union[RunnerConfig, ControllerConfig, None] = None,
        route: Optional[Route] = None,
        remote: bool = True,
        dry_run: bool = False,
        log: Union[str, os.PathLike, None] = None,
        *,
        controller: Optional[StepController] = None,
        metadata: Optional[Mapping[str, Any]] = None,
    ) -> None:
        if isinstance(config, ControllerConfig):
            config = RunnerConfig(controller=config)
        self.config = (config or RunnerConfig()).validate()
        self._conn = connection
        self._controller: StepController = (
            controller if controller is not None else Controller(self.config.controller_config())
        )
        if self._controller.state_source != "estimate":
            raise ValueError(
                f"controller.state_source: {self._controller.state_source!r} (the onboard "
                "runner has no ground truth; expected 'estimate')"
            )
        self._route = route
        self._remote = bool(remote)
        self._dry_run = bool(dry_run)
        self._log_path = None if log is None else os.fspath(log)
        self._metadata = dict(metadata or {})
        cfg = self.config
        self._safety = CommandSafety(cfg.power_protect_factor, cfg.position_protect_limit)
        self._watchdog = CommWatchdog(cfg.watchdog_s)
        self._teleop = RemoteTeleop(cfg.teleop)
        self._damping = MotorCommand.damping(cfg.damping_kd)
        self._damping.mode[:] = MODE_DAMPING
        self._stand_command = Command(gait="stand", body_height=cfg.teleop.body_height)
        self._rearm = threading.Event()
        self._state = RunnerState.WAIT_STATE
        self._latest: Optional[LowState] = None
        self._sticks = RemoteEvents()
        self._standup: Optional[StandUp] = None
        self._t_enter = 0.0
        self._walking = True
        self._final = False
        self._damping_reason: Optional[str] = None
        self._controller_error: Optional[str] = None
        self._row = RunnerRow()  # the log record of the current tick, built in place
        self._state_ticks = [0] * len(RunnerState)  # indexed by state
        self._timing = LoopTiming(CONTROL_DT)
        self._clock = FixedRateClock(CONTROL_DT, cfg.spin_s)
        self._realtime = RealtimeSettings(cfg.rt_priority, cfg.cpu)
        self._gc_managed = False  # True while run() owns the collector (gc_freeze)
        self._log: Optional[LogWriter] = None
        self._t0 = 0.0
        self._loop_tick = 0
        self._ran = False

    @property
    def state(self) -> RunnerState:
        """The current state."""
        return self._state

    def rearm(self) -> None:
        """Asks to leave a watchdog DAMPING (into STAND_UP) once valid states arrive again;
        ignored in a final DAMPING. Safe to call from another thread."""
        self._rearm.set()

    # ---- state changes ------------------------------------------------------------------------
    def _enter(self, state: RunnerState, now: float) -> None:
        if state != self._state:
            _log.info("runner: %s -> %s", self._state.name, state.name)
            if self._gc_managed:  # no collection pause while walking; catch up elsewhere
                gc.disable() if state == RunnerState.WALK else gc.enable()
        self._state = state
        self._t_enter = now

    def _enter_standup(self, state: LowState, now: float) -> None:
        cfg = self.config
        self._standup = StandUp(state.q, cfg.stand_duration_s, cfg.stand_kp, cfg.stand_kd)
        self._enter(RunnerState.STAND_UP, now)

    def _enter_walk(self, state: LowState, now: float) -> bool:
        try:
            self._controller.reset(state)
        except Exception as exc:
            self._controller_failed(exc, now)
            return False
        self._walking = True
        self._enter(RunnerState.WALK, now)
        return True

    def _enter_damping(self, reason: str, now: float, *, final: bool) -> None:
        if self._final:
            return
        if self._state != RunnerState.DAMPING or final:
            _log.warning("runner: damping: %s", reason)
        self._damping_reason = reason
        self._final = final
        self._rearm.clear()
        self._enter(RunnerState.DAMPING, now)

    def _controller_failed(self, exc: Exception, now: float) -> None:
        self._controller_error = f"{type(exc).__name__}: {exc}"
        _log.error("runner: controller error", exc_info=exc)
        self._enter_damping(f"controller error: {self._controller_error}", now, final=True)

    # ---- one tick -----------------------------------------------------------------------------
    def _tick(self, scheduled: float, now: float) -> None:
        state = self._conn.recv_latest()
        fresh = state is not None
        if fresh:
            self._latest = state
            self._watchdog.feed(now)
        latest = self._latest
        events = None
        if self._remote and state is not None:  # a fresh reading
            events = self._teleop.update(state.wireless_remote)
            self._sticks = events
        code = self._transitions(latest, events, now)
        cmd, user, status, more = self._compute(latest, events, now)
        code |= more
        if cmd is not None and latest is not None and self._state is not _DAMPING:
            failed = self._safety.check(
                cmd, latest, position_protect=self._standing(now)
            )
            if failed:
                code |= failed
                if not self._dry_run:
                    self._enter_damping(
                        f"safety: {safety_names(failed)[0]}: {self._safety.last_message}",
                        now, final=True,
                    )
        send_cmd = self._state is not _DAMPING and cmd is not None and not self._dry_run
        sent = SENT_COMMAND if send_cmd else SENT_DAMPING
        try:
            self._conn.send(cmd if send_cmd and cmd is not None else self._damping)
        except BadValueError as exc:  # the wire cannot carry the command: stop
            code |= SAFETY_ENCODE
            self._enter_damping(f"encode error: {exc}", now, final=True)
            self._conn.send(self._damping)
            sent = SENT_DAMPING
        self._state_ticks[self._state] += 1
        self._write_log(scheduled, now, fresh, latest, user, cmd, sent, code, status)

    def _standing(self, now: float) -> bool:
        if self._state is _WALK:
            return True
        return (
            self._state is _STAND_UP
            and self._standup is not None
            and self._standup.done(now - self._t_enter)
        )

    def _transitions(
        self, latest: Optional[LowState], events: Optional[RemoteEvents], now: float
    ) -> int:
        """State changes that do not depend on the computed command; returns safety bits."""
        s = self._state
        if events is not None and events.stop:
            self._enter_damping("remote stop (B)", now, final=True)
            return 0
        if s is _WAIT_STATE and latest is not None:
            self._enter_standup(latest, now)
        elif (s is _STAND_UP or s is _WALK) and self._watchdog.expired(now):
            age_ms = 1e3 * self._watchdog.age(now)
            self._enter_damping(
                f"watchdog: no valid LowState for {age_ms:.1f} ms", now, final=False
            )
            return SAFETY_WATCHDOG
        elif s is _DAMPING and not self._final and latest is not None:
            wants = self._rearm.is_set() or (events is not None and events.rearm)
            if wants and not self._watchdog.expired(now):
                self._rearm.clear()
                self._enter_standup(latest, now)
        return 0

    def _compute(
        self, latest: Optional[LowState], events: Optional[RemoteEvents], now: float
    ) -> tuple[Optional[MotorCommand], Optional[Command], bool, int]:
        """The command of the current state: (motor command or None for damping, user
        command, whether the controller status was read into the log row, safety bits)."""
        toggle = events is not None and events.toggle and self._route is None
        if self._state is _STAND_UP and latest is not None:
            assert self._standup is not None
            t = now - self._t_enter
            cmd = self._standup.command(t)
            if self._standup.done(t):
                settled = t >= self._standup.duration + self.config.stand_settle_s
                if (self._route is not None and settled) or toggle:
                    toggle = False  # this press started walking
                    if not self._enter_walk(latest, now):
                        return cmd, None, False, SAFETY_CONTROLLER
            if self._state is _STAND_UP:
                return cmd, None, False, 0
        if self._state is _WALK and latest is not None:
            if toggle:
                self._walking = not self._walking
            user = self._user_command(now)
            try:
                cmd = self._controller.step(latest, user)
                if self._log is not None:
                    self._row.status.read(self._controller)
            except Exception as exc:  # any controller failure ends in damping
                self._controller_failed(exc, now)
                return None, user, False, SAFETY_CONTROLLER
            return cmd, user, self._log is not None, 0
        return None, None, False, 0

    def _user_command(self, now: float) -> Command:
        if self._route is not None:
            return self._route.command_at(now - self._t_enter)
        if not self._walking:
            return self._stand_command
        return self._teleop.command(self._sticks)

    # ---- log ----------------------------------------------------------------------------------
    def _open_log(self) -> None:
        if self._log_path is None:
            return
        from ... import __version__

        metadata = {
            "software": "proprio_safe",
            "version": __version__,
            "robot_address": _peer_of(self._conn),
            "config": dataclasses.asdict(self.config),
            "dry_run": self._dry_run,
            "remote": self._remote,
            "route": None if self._route is None else [
                {"duration": s.duration, **dataclasses.asdict(s.command)}
                for s in self._route.segments
            ],
            "control_dt": CONTROL_DT,
            "start_unix_time": time.time(),
            **self._metadata,
        }
        self._log = LogWriter(self._log_path, RUNNER_RECORD, kind="runner", metadata=metadata)

    def _write_log(
        self,
        scheduled: float,
        now: float,
        fresh: bool,
        latest: Optional[LowState],
        user: Optional[Command],
        cmd: Optional[MotorCommand],
        sent: int,
        code: int,
        status: bool,
    ) -> None:
        """Builds this tick's record in :attr:`_row` (the status columns were read in
        :meth:`_compute` when ``status``) and appends it to the log."""
        log = self._log
        if log is None:
            return
        row = self._row
        row.head(now - self._t0, scheduled - self._t0, time.perf_counter() - now,
                 self._loop_tick, int(self._state), sent, code, fresh, self._watchdog.age(now),
                 0 if latest is None else latest.tick)
        row.state(latest)
        if user is None:
            row.no_user()
        else:
            row.user(user.vx, user.vy, user.yaw_rate, _GAIT_INDEX[user.gait])
        row.command(cmd)
        if not status:
            row.status.clear()
        row.link(self._conn.counters)
        log.append(row.buffer)

    # ---- the loop -----------------------------------------------------------------------------
    def run(self, seconds: Optional[float] = None, *, max_ticks: Optional[int] = None) -> RunResult:
        """Runs the loop until ``seconds`` of wall time or ``max_ticks`` loop ticks, whichever
        comes first (both None: until B, Ctrl-C or a final damping), then sends damping for
        ``shutdown_s``. Never raises for what happens inside the loop (the reason is in the
        result); a runner runs once."""
        if self._ran:
            raise RuntimeError("OnboardRunner.run: a runner runs once; make a new one")
        self._ran = True
        if seconds is not None and not (np.isfinite(seconds) and seconds > 0):
            raise ValueError(f"seconds: {seconds!r} (expected a duration > 0 in s, or None)")
        if max_ticks is not None and (isinstance(max_ticks, bool) or int(max_ticks) != max_ticks
                                      or max_ticks < 1):
            raise ValueError(f"max_ticks: {max_ticks!r} (expected an integer >= 1, or None)")
        self._open_log()
        try:
            self._realtime.apply()
        except Exception as exc:  # refused before the loop: nothing was sent
            self._close_log(f"setup error: {exc}")
            raise
        gc_enabled = gc.isenabled()
        if self.config.gc_freeze and gc_enabled:
            gc.collect()
            gc.freeze()  # what exists now is never scanned again
            self._gc_managed = True
        try:
            return self._run_loop(seconds, max_ticks)
        finally:
            self._realtime.restore()
            if self._gc_managed:
                self._gc_managed = False
                gc.unfreeze()
                gc.enable()

    def _run_loop(self, seconds: Optional[float], max_ticks: Optional[int]) -> RunResult:
        clock = self._clock
        self._t0 = clock.start()
        end = None if seconds is None else self._t0 + float(seconds)
        reason = "time limit"
        try:
            while True:
                scheduled, now = clock.wait()
                self._tick(scheduled, now)
                self._timing.record(scheduled, now, time.perf_counter())
                self._loop_tick += 1
                if self._final:
                    reason = self._damping_reason or "damping"
                    break
                if (end is not None and now >= end) or self._loop_tick == max_ticks:
                    break
        except KeyboardInterrupt:
            reason = "interrupted (Ctrl-C)"
        except Exception as exc:  # a bug or a broken link must still end in damping
            _log.exception("runner: loop failed")
            reason = f"exception: {type(exc).__name__}: {exc}"
        ticks = self._timing.ticks
        self._shutdown(reason)
        return self._result(reason, ticks)

    def _shutdown(self, reason: str) -> None:
        """Damping for ``shutdown_s`` (the first one at once); a second Ctrl-C cuts it short."""
        now = time.perf_counter()
        if not self._final:
            self._enter_damping(reason, now, final=True)
        try:
            self._send_damping_tick(now, now)
            t_end = now + self.config.shutdown_s
            while now < t_end:
                scheduled, now = self._clock.wait()
                self._send_damping_tick(scheduled, now)
        except KeyboardInterrupt:
            _log.warning("runner: shutdown damping cut short by Ctrl-C")
        finally:
            self._close_log(reason)

    def _send_damping_tick(self, scheduled: float, now: float) -> None:
        try:
            state = self._conn.recv_latest()
            if state is not None:
                self._latest = state
                self._watchdog.feed(now)
            self._conn.send(self._damping)
            self._state_ticks[_DAMPING] += 1
            self._write_log(scheduled, now, state is not None, self._latest, None, None,
                            SENT_DAMPING, 0, False)
        except Exception:  # keep sending damping whatever the log or the link does
            _log.exception("runner: error during the shutdown damping")
        self._loop_tick += 1

    def _close_log(self, reason: str) -> None:
        if self._log is None:
            return
        footer = {
            "exit_reason": reason,
            "damping_reason": self._damping_reason,
            "controller_error": self._controller_error,
            "timing": self._timing.summary(self._clock.missed).as_dict(),
            "counters": dataclasses.asdict(self._conn.counters),
            "safety_trips": dict(self._safety.trips),
            "status_keys_missing": sorted(self._row.status.missing),
        }
        try:
            self._log.close(footer)
        except OSError:
            _log.exception("runner: the log could not be written completely")

    def _result(self, reason: str, ticks: int) -> RunResult:
        log = self._log
        return RunResult(
            exit_reason=reason,
            damping_reason=self._damping_reason,
            ticks=ticks,
            ticks_per_state={st.name: self._state_ticks[st] for st in RunnerState},
            timing=self._timing.summary(self._clock.missed),
            counters=dataclasses.replace(self._conn.counters),
            safety_trips=dict(self._safety.trips),
            safety_message=self._safety.last_message,
            controller_error=self._controller_error,
            remote_errors=self._teleop.errors,
            dry_run=self._dry_run,
            log_path=self._log_path,
            log_records=0 if log is None else log.records,
            log_dropped=0 if log is None else log.dropped,
            status_keys_missing=sorted(self._row.status.missing),
        )
