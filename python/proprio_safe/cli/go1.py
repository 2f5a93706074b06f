"""The ``proprio-safe go1`` command group: ``emulate`` (a MuJoCo Go1 on a UDP port) and ``run``
(the onboard runner against a robot or an emulator)."""

from __future__ import annotations

import argparse
import contextlib
import logging
import signal
import time
from typing import Any, Iterator

from ..jsonio import dumps, write_json
from .args import add_json_option, add_scene_option, positive_seconds

#: Exit reasons of a run that are a normal end (exit code 0).
NORMAL_EXITS = ("time limit", "remote stop (B)", "interrupted (Ctrl-C)")


def _setup_logging() -> None:
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


@contextlib.contextmanager
def _sigterm_as_ctrl_c() -> Iterator[None]:
    """SIGTERM (a service manager stopping us) takes the Ctrl-C path: damping, then exit."""
    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _cmd_emulate(args: argparse.Namespace) -> int:
    from ..go1.emulator.server import Go1Emulator

    _setup_logging()
    emu = Go1Emulator(
        args.scene, port=args.port, host=args.host, seed=args.seed, pose=args.pose,
        realtime=not args.lockstep, log=args.log, rt_priority=args.rt_priority, cpu=args.cpu,
    )
    print(f"Go1 emulator on udp://{emu.address[0]}:{emu.address[1]} scene {args.scene} "
          f"({'lock-step' if args.lockstep else 'real time'}); Ctrl-C stops", flush=True)
    end = None if args.seconds is None else time.monotonic() + args.seconds
    with _sigterm_as_ctrl_c():
        emu.start()
        try:
            while emu.running and (end is None or time.monotonic() < end):
                time.sleep(0.05)
        except KeyboardInterrupt:
            pass
        finally:
            emu.stop()
    truth = emu.truth()
    c = emu.counters
    summary = {
        "sim_time_s": emu.sim_time,
        "sim_ticks": emu.sim_ticks,
        "commands_received": emu.commands_received,
        "commands_rejected": emu.commands_rejected,
        "states_sent": emu.states_sent,
        "datagrams": {"received": c.received, "accepted": c.accepted, "crc_errors": c.crc_errors,
                      "bad_length": c.bad_length, "bad_head": c.bad_head,
                      "bad_value": c.bad_value},
        "final_base_pos": [float(v) for v in truth.base_pos],
        "fell": emu.fell(),
        "error": None if emu.error is None else repr(emu.error),
    }
    if not args.lockstep:
        summary["timing"] = emu.timing().as_dict()
    # strict JSON; the timing of a loop that never ticked is null
    print(dumps(summary, non_finite="null"))
    return 1 if emu.error is not None else 0


def runner_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """RunnerConfig fields set on the command line (--mpc, --rt-priority, --cpu)."""
    out: dict[str, Any] = {}
    if args.mpc is not None:
        out["mpc_execution"] = args.mpc
    if args.rt_priority is not None:
        out["rt_priority"] = args.rt_priority
    if args.cpu is not None:
        out["cpu"] = args.cpu
    return out


def _cmd_run(args: argparse.Namespace) -> int:
    import dataclasses
    import sys

    from ..go1.link.connection import Go1Connection
    from ..go1.runner.config import RunnerConfig, load_runner_config
    from ..go1.runner.onboard import OnboardRunner
    from ..go1.runner.realtime import RealtimeSetupError
    from ..route import load_route

    _setup_logging()
    config = load_runner_config(args.config) if args.config else RunnerConfig()
    config = dataclasses.replace(config, **runner_overrides(args)).validate()
    route = load_route(args.route) if args.route else None
    with Go1Connection(args.robot_ip, args.robot_port, args.local_port) as conn:
        runner = OnboardRunner(
            conn, config, route=route, remote=not args.no_remote, dry_run=args.dry_run,
            log=args.log,
            metadata={"robot_ip": args.robot_ip, "robot_port": args.robot_port,
                      "local_port": args.local_port},
        )
        with _sigterm_as_ctrl_c():
            try:
                result = runner.run(seconds=args.seconds)
            except RealtimeSetupError as exc:
                print(f"proprio-safe go1 run: {exc}", file=sys.stderr, flush=True)
                return 2
    print(result.report(), flush=True)
    if args.json:
        write_json(args.json, result.as_dict(), non_finite="null")
    return 0 if result.exit_reason in NORMAL_EXITS else 1


def register(subparsers: Any) -> None:
    """Adds ``go1 emulate`` and ``go1 run`` to the top-level sub-parsers."""
    go1 = subparsers.add_parser("go1", help="Go1 low-level link: emulator and onboard runner")
    go1_sub = go1.add_subparsers(dest="go1_command", metavar="ACTION")

    p = go1_sub.add_parser("emulate", help="serve a MuJoCo Go1 on a UDP port (robot side)")
    add_scene_option(p)
    p.add_argument("--port", type=int, default=8007, help="UDP port to serve (default 8007)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--seconds", type=positive_seconds, default=None,
                   help="stop after this many seconds (default: until Ctrl-C)")
    p.add_argument("--log", default=None, help="write an emulator log (docs/go1_logs.md)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--pose", choices=("lying", "stand"), default="lying")
    p.add_argument("--lockstep", action="store_true",
                   help="one simulation tick per received command instead of real time")
    p.add_argument("--rt-priority", type=int, default=0, metavar="N",
                   help="run the emulator thread SCHED_FIFO at priority N (0: normal)")
    p.add_argument("--cpu", type=int, default=-1, metavar="K",
                   help="pin the emulator thread to CPU K (-1: no pinning)")
    p.set_defaults(func=_cmd_emulate)

    p = go1_sub.add_parser("run", help="run the onboard controller loop against a Go1")
    p.add_argument("--robot-ip", required=True, help="the robot (192.168.123.10 on a Go1)")
    p.add_argument("--robot-port", type=int, default=8007)
    p.add_argument("--local-port", type=int, default=8080)
    p.add_argument("--dry-run", action="store_true", help="compute and log, send only damping")
    p.add_argument("--log", default=None, help="write a runner log (docs/go1_logs.md)")
    p.add_argument("--route", default=None, help="route TOML file (default: the remote)")
    p.add_argument("--seconds", type=positive_seconds, default=None,
                   help="stop after this many seconds (default: until B or Ctrl-C)")
    p.add_argument("--config", default=None, help="controller + [runner] configuration TOML")
    p.add_argument("--no-remote", action="store_true", help="ignore the wireless remote")
    add_json_option(p, "the run result")
    p.add_argument("--mpc", choices=("sync", "async", "config"), default=None,
                   help="MPC execution (default async: on the controller's solver thread; "
                        "config: as the controller configuration says)")
    p.add_argument("--rt-priority", type=int, default=None, metavar="N",
                   help="run the loop thread SCHED_FIFO at priority N (1..99; needs root or "
                        "CAP_SYS_NICE)")
    p.add_argument("--cpu", type=int, default=None, metavar="K",
                   help="pin the loop thread to CPU K")
    p.set_defaults(func=_cmd_run)
