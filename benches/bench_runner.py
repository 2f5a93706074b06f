"""Loop timing of the onboard runner against the emulator on loopback, per MPC execution mode.

For each mode of ``--mpc`` (default ``sync,async``), one after the other: the emulator
(``proprio-safe go1 emulate``, real time) runs in its own process, as a robot would; the runner
runs here with a route (stand up from lying, then trot at 0.3 m/s) for ``--seconds``.

Reported per mode (table + ``--json PATH``):

* deadline misses: ticks that started more than 1 ms after their deadline plus the deadlines
  the clock skipped (a tick more than a period late), over all deadlines; overruns (work ended
  after the next deadline);
* period and jitter (lateness) p50/p99/max, overall and per runner state;
* work p50/p99/max in WALK on the ticks where the MPC solve counter moved (sync: the tick
  solved; async: it picked up a finished solution and handed over the next problem) and on
  the others;
* the MPC solve time (``last_solve_time_s`` when the counter moved) and, when the controller
  reports it, the age of the solution in use (``mpc_solution_age_s``);
* the emulator's own loop: period, work, overruns.

``--rt-priority N`` and ``--cpu K,L`` run the runner and the emulator SCHED_FIFO / pinned
(runner on K, emulator on L). Mode ``config`` runs the controller configuration's own MPC
setting. The machine's load is printed: on a shared machine the figures are only comparable
within one run.

Run: ``python benches/bench_runner.py --seconds 60 --json bench_runner.json``. The per-stage
cost of one tick (decode, controller, status, safety, encode, log), old tree vs new, is
``benches/bench_runner_tick.py``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from proprio_safe.controller import Command
from proprio_safe.go1.link.connection import Go1Connection
from proprio_safe.go1.logs.log import read_log
from proprio_safe.go1.runner.config import RunnerConfig
from proprio_safe.go1.runner.onboard import OnboardRunner, RunnerState
from proprio_safe.jsonio import write_json
from proprio_safe.route import Route

LATE_S = 0.001  # a tick starting later than this after its deadline missed it


def served_port(banner: str) -> int:
    """The port in the emulator's first line, "Go1 emulator on udp://HOST:PORT ..."."""
    return int(banner.split("udp://", 1)[1].split()[0].rsplit(":", 1)[1])


def stats_ms(values_s: np.ndarray) -> dict[str, float]:
    values_s = values_s[np.isfinite(values_s)]
    if values_s.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan"), "n": 0}
    v = 1e3 * values_s
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
            "max": float(v.max()), "n": int(v.size)}


def per_state(log: dict) -> dict[str, dict]:
    """Period, jitter and work statistics of the loop ticks, overall and per state."""
    t, sched = log["t"], log["t_scheduled"]
    work, state = log["work_s"].astype(float), log["runner_state"]
    period = np.diff(t, prepend=np.nan)
    out = {}
    for name, mask in [("all", np.ones(len(t), bool))] + [
        (s.name, state == int(s)) for s in RunnerState
    ]:
        out[name] = {
            "ticks": int(mask.sum()),
            "period_ms": stats_ms(period[mask]),
            "jitter_ms": stats_ms((t - sched)[mask]),
            "work_ms": stats_ms(work[mask]),
        }
    return out


def mpc_ticks(log: dict) -> dict[str, dict]:
    """WALK work on MPC ticks (solve counter moved) and the others; solve time; solution age."""
    walk = log["runner_state"] == int(RunnerState.WALK)
    solves = log["mpc_solves"].astype(np.int64)
    moved = np.zeros(len(solves), bool)
    moved[1:] = solves[1:] != solves[:-1]
    work = log["work_s"].astype(float)
    return {
        "work_ms_mpc_ticks": stats_ms(work[walk & moved]),
        "work_ms_other_ticks": stats_ms(work[walk & ~moved]),
        "solve_time_ms": stats_ms(log["last_solve_time_s"].astype(float)[walk & moved]),
        "solution_age_ms": stats_ms(log["mpc_solution_age_s"].astype(float)[walk]),
        "solves": int(solves[walk].max() - solves[walk].min()) if walk.any() else 0,
    }


def run_mode(mode: str, args: argparse.Namespace) -> dict:
    cpus = [int(c) for c in args.cpu.split(",")] if args.cpu else [-1, -1]
    emulator = subprocess.Popen(
        [sys.executable, "-m", "proprio_safe.cli", "go1", "emulate", "--port", "0",
         "--seconds", str(args.seconds + 30.0), "--rt-priority", str(args.rt_priority),
         "--cpu", str(cpus[-1])],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    assert emulator.stdout is not None
    port = served_port(emulator.stdout.readline().strip())  # printed once the socket is bound
    config = RunnerConfig(mpc_execution=mode, rt_priority=args.rt_priority, cpu=cpus[0],
                          watchdog_s=args.watchdog_s)
    walk_s = args.seconds - config.stand_duration_s - config.stand_settle_s
    with tempfile.TemporaryDirectory() as tmp:
        log_path = Path(tmp) / "bench.log"
        with Go1Connection("127.0.0.1", port, 0, local_ip="127.0.0.1") as conn:
            runner = OnboardRunner(conn, config, route=Route.constant(Command(vx=0.3), walk_s),
                                   remote=False, log=log_path)
            result = runner.run(seconds=args.seconds)
        log = read_log(log_path)
    emulator.send_signal(signal.SIGINT)
    out, _ = emulator.communicate(timeout=30)
    emu = json.loads(out[out.index("{"):])
    main_ticks = log["loop_tick"] < result.ticks  # without the shutdown ticks
    log = {k: v[main_ticks] for k, v in log.items() if k != "meta"}
    late = int(((log["t"] - log["t_scheduled"]) > LATE_S).sum())
    deadlines = result.ticks + result.timing.missed
    et = emu.get("timing", {})
    return {
        "mode": mode,
        "config": dataclasses.asdict(config) | {"controller": None},
        "exit_reason": result.exit_reason,
        "ticks_per_state": result.ticks_per_state,
        "deadlines": deadlines,
        "deadline_misses": late + result.timing.missed,
        "deadline_miss_fraction": (late + result.timing.missed) / max(deadlines, 1),
        "overruns": result.timing.overruns,
        "per_state": per_state(log),
        "mpc": mpc_ticks(log),
        "emulator": {"timing": et, "overrun_fraction": et.get("overruns", 0)
                     / max(et.get("ticks", 1), 1), "fell": emu.get("fell")},
        "link": dataclasses.asdict(result.counters),
    }


def print_mode(r: dict) -> None:
    print(f"\n== mpc {r['mode']}: exit {r['exit_reason']}; ticks {r['ticks_per_state']}")
    print(f"deadline misses (> {1e3 * LATE_S:g} ms late or skipped) {r['deadline_misses']} of "
          f"{r['deadlines']} = {100 * r['deadline_miss_fraction']:.2f} %; overruns "
          f"{r['overruns']}")
    print(f"{'ticks':18s} {'n':>6s} | {'period ms':^23s} | {'jitter ms':^23s} | "
          f"{'work ms':^23s}")
    for name, row in r["per_state"].items():
        if row["ticks"]:
            cells = " | ".join(" ".join(f"{row[k][s]:7.3f}" for s in ("p50", "p99", "max"))
                               for k in ("period_ms", "jitter_ms", "work_ms"))
            print(f"{name:18s} {row['ticks']:6d} | {cells}")
    m = r["mpc"]
    for key in ("work_ms_mpc_ticks", "work_ms_other_ticks", "solve_time_ms", "solution_age_ms"):
        s = m[key]
        print(f"{key:22s} n {s['n']:6d}  p50 {s['p50']:7.3f}  p99 {s['p99']:7.3f}  "
              f"max {s['max']:7.3f}")
    et = r["emulator"]["timing"]
    if et:
        print(f"emulator: period p50 {et['period_ms']['p50']:.3f} p99 {et['period_ms']['p99']:.3f}"
              f" max {et['period_ms']['max']:.3f} ms; work p50 {et['work_ms']['p50']:.3f} p99 "
              f"{et['work_ms']['p99']:.3f} ms; overruns {et['overruns']} of {et['ticks']} "
              f"({100 * r['emulator']['overrun_fraction']:.2f} %)")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="runner duration per mode, s")
    parser.add_argument("--mpc", default="sync,async",
                        help="comma-separated MPC modes to run: sync, async, config")
    parser.add_argument("--rt-priority", type=int, default=0,
                        help="SCHED_FIFO priority of runner and emulator loops (0: normal)")
    parser.add_argument("--cpu", default=None, help="K,L: pin the runner to K, emulator to L")
    parser.add_argument("--watchdog-s", type=float, default=RunnerConfig().watchdog_s,
                        help="runner watchdog, s (raise it on a heavily loaded machine)")
    parser.add_argument("--json", default=None, help="write the results as JSON here")
    args = parser.parse_args()
    load_before = os.getloadavg()
    results = []
    for mode in args.mpc.split(","):
        results.append(run_mode(mode.strip(), args))
        print_mode(results[-1])
    load = os.getloadavg()
    print(f"\nmachine: {os.cpu_count()} CPUs, load average {load_before[0]:.2f} before, "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f} after, Python {platform.python_version()}")
    if args.json:
        write_json(args.json, {
            "seconds": args.seconds, "rt_priority": args.rt_priority, "cpu": args.cpu,
            "modes": results,
            "machine": {"cpus": os.cpu_count(), "load_average_before": list(load_before),
                        "load_average_after": list(load), "python": platform.python_version(),
                        "platform": platform.platform()},
        }, non_finite="null")
    return 0


if __name__ == "__main__":
    sys.exit(main())
