"""Parameters of the onboard runner (:mod:`proprio_safe.go1.runner.onboard`), loadable from TOML.

A runner configuration file is a controller configuration file (:mod:`proprio_safe.config`)
with one more table, ``[runner]``, whose keys are the fields of :class:`RunnerConfig` below
(except ``controller``) and ``[runner.teleop]`` for :class:`TeleopConfig`::

    state_source = "estimate"
    [mpc]
    horizon = 10
    [runner]
    watchdog_s = 0.02
    power_protect_factor = 4
    mpc_execution = "async"
    rt_priority = 10
    [runner.teleop]
    max_vx = 0.5
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Any, Mapping

from ...config import (
    ConfigError,
    ControllerConfig,
    bounded,
    build_dataclass,
    check_fields,
    config_from_dict,
    one_of,
    read_toml_file,
)
from ...controller import GAITS

#: Values of :attr:`RunnerConfig.mpc_execution`.
MPC_EXECUTIONS = ("async", "sync", "config")
#: Values of :attr:`TeleopConfig.gait`: the controller's gaits but ``stand``.
WALKING_GAITS = tuple(g for g in GAITS if g != "stand")


@dataclass(frozen=True)
class TeleopConfig:
    """Wireless-remote mapping in the WALK state.

    Left stick up (``ly`` > 0) walks forward, left stick right (``lx`` > 0) walks right, right
    stick right (``rx`` > 0) turns clockwise. Stick values are -1..1 (a reading outside
    ``[-1, 1]`` or not finite is rejected and counted); within ``deadband`` of zero they read 0.

    Attributes:
        max_vx: forward speed at full ``ly``, m/s.
        max_vy: lateral speed at full ``lx``, m/s.
        max_yaw_rate: yaw rate at full ``rx``, rad/s.
        deadband: stick magnitude below which an axis reads 0 (-).
        gait: gait while walking (one of the controller's gaits except ``stand``).
        body_height: commanded trunk height above the support plane, m.
    """

    max_vx: float = bounded(0.5, 0.0, 2.0)
    max_vy: float = bounded(0.3, 0.0, 1.0)
    max_yaw_rate: float = bounded(1.0, 0.0, 3.0)
    deadband: float = bounded(0.05, 0.0, 0.5)
    gait: str = one_of("trot", WALKING_GAITS)
    body_height: float = bounded(0.28, 0.15, 0.40)

    def validate(self, prefix: str = "runner.teleop") -> TeleopConfig:
        """Checks every value (kinds, intervals, names); returns self. Raises ConfigError
        naming the key."""
        check_fields(self, f"{prefix}.")
        return self


@dataclass(frozen=True)
class RunnerConfig:
    """Everything :class:`~proprio_safe.go1.runner.onboard.OnboardRunner` needs besides the link.

    Attributes:
        controller: the controller configuration; its ``state_source`` must be ``"estimate"``
            (the robot has no ground truth).
        watchdog_s: no valid LowState for this long -> damping, s (20 ms: 10 control ticks).
        damping_kd: damping gain of the damping command (mode 0x00, Kd only), N m s/rad.
        stand_kp: joint stiffness of the stand-up, N m/rad (with 60 the joints of the ~13 kg
            robot hold the stand pose within about 0.1 rad, trunk about 0.27 m high in the
            emulator; stiffer is harsher when the feet touch down).
        stand_kd: joint damping of the stand-up, N m s/rad.
        stand_duration_s: time to interpolate from the measured pose to the stand pose, s.
        stand_settle_s: with a route: time held in the stand pose before walking starts, s.
        power_protect_factor: factor of the SDK's PowerProtect (limit = factor x 100 W, 1..10;
            the SDK examples use 1 for slow position moves; a 0.3 m/s trot in the emulator
            peaks near 150 W).
        position_protect_limit: margin of the SDK's PositionProtect inside the joint ranges,
            rad (its default 0.087); applied once standing (the lying pose is closer to the
            knee limit than that).
        shutdown_s: damping commands are sent for this long when the run ends, s.
        spin_s: busy-wait before each loop deadline, s.
        mpc_execution: how the controller the runner builds solves its MPC: ``"async"``
            (default: on the controller's solver thread, the loop never waits for it),
            ``"sync"`` (inline in the tick), or ``"config"`` (as ``controller.mpc.execution``
            says). Overrides ``[mpc] execution`` of the controller configuration.
        mpc_latency_ticks: with ``"sync"``/``"async"``, the controller's
            ``mpc.latency_ticks``: -1 for None (default: real time, the newest finished
            solution), d >= 0 to apply the solution of tick k from tick k + d.
        rt_priority: SCHED_FIFO priority of the loop thread, 1..99 (0: keep the normal
            scheduler). Needs root, CAP_SYS_NICE or an RLIMIT_RTPRIO allowance.
        cpu: pin the loop thread to this CPU (-1: no pinning).
        gc_freeze: before the loop, collect and freeze every object built so far
            (``gc.freeze``), and disable automatic collection while walking (enabled again in
            the other states, where a collection pause is harmless).
        teleop: the remote mapping.
    """

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    watchdog_s: float = bounded(0.020, 0.002, 1.0)
    damping_kd: float = bounded(2.0, 0.0, 10.0)
    stand_kp: float = bounded(60.0, 0.0, 200.0, lo_open=True)
    stand_kd: float = bounded(3.0, 0.0, 20.0)
    stand_duration_s: float = bounded(1.5, 0.1, 10.0)
    stand_settle_s: float = bounded(0.5, 0.0, 10.0)
    power_protect_factor: int = bounded(4, 1, 10)
    position_protect_limit: float = bounded(0.087, 0.0, 0.5)
    shutdown_s: float = bounded(0.2, 0.0, 5.0)
    spin_s: float = bounded(0.0002, 0.0, 0.0015)
    mpc_execution: str = one_of("async", MPC_EXECUTIONS)
    mpc_latency_ticks: int = bounded(-1, -1, 1000)
    rt_priority: int = bounded(0, 0, 99)
    cpu: int = bounded(-1, -1, 4095)
    gc_freeze: bool = True
    teleop: TeleopConfig = field(default_factory=TeleopConfig)

    def controller_config(self) -> ControllerConfig:
        """The configuration of the controller the runner builds: ``controller`` with
        ``mpc.execution`` and ``mpc.latency_ticks`` from ``mpc_execution`` and
        ``mpc_latency_ticks`` (unchanged for ``"config"``)."""
        cfg = self.controller
        if self.mpc_execution == "config":
            return cfg
        latency = None if self.mpc_latency_ticks < 0 else self.mpc_latency_ticks
        mpc = dataclasses.replace(cfg.mpc, execution=self.mpc_execution, latency_ticks=latency)
        return dataclasses.replace(cfg, mpc=mpc)

    def validate(self) -> RunnerConfig:
        """Checks every value; returns self. Raises ConfigError naming the key."""
        self.controller.validate()
        if self.controller.state_source != "estimate":
            raise ConfigError(
                f"state_source: {self.controller.state_source!r} (the onboard runner has no "
                "ground truth; expected 'estimate')"
            )
        check_fields(self, "runner.")
        self.teleop.validate()
        return self


def runner_config_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> RunnerConfig:
    """A validated RunnerConfig from a nested mapping: the controller tables plus ``runner``."""
    data = dict(data)
    runner = data.pop("runner", {})
    if not isinstance(runner, Mapping):
        raise ConfigError(f"{source}: runner: expected a table, got {type(runner).__name__}")
    controller = config_from_dict(data, source)
    try:
        cfg = build_dataclass(RunnerConfig, runner, "runner.", exclude=frozenset({"controller"}))
        return dataclasses.replace(cfg, controller=controller).validate()
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None


def load_runner_config(path: str | os.PathLike[str]) -> RunnerConfig:
    """Reads a runner configuration TOML file; missing keys keep their documented defaults."""
    return runner_config_from_dict(read_toml_file(path), source=os.fspath(path))
