"""Loop timing of the onboard runner against the emulator on loopback.

The emulator (``proprio-safe go1 emulate``, real time) runs in its own process, as a robot
would; the runner runs here with a route (stand up from lying, then trot at 0.3 m/s) for
``--seconds``. Printed: period, jitter (lateness of each tick against its absolute schedule)
and work time per tick, p50/p99/max, overall and per runner state, plus overruns and missed
deadlines; the emulator's own loop timing; the machine's load. ``--json PATH`` writes the same.

Run: ``python benches/bench_runner.py --seconds 10 --json bench_runner.json``.
"""

from __future__ import annotations

import argparse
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
from proprio_safe.experiments.route import Route
from proprio_safe.go1.connection import Go1Connection
from proprio_safe.go1.log import read_log
from proprio_safe.go1.runner import OnboardRunner, RunnerState
from proprio_safe.go1.runner_config import RunnerConfig


def served_port(banner: str) -> int:
    """The port in the emulator's first line, "Go1 emulator on udp://HOST:PORT ..."."""
    return int(banner.split("udp://", 1)[1].split()[0].rsplit(":", 1)[1])


def stats_ms(values_s: np.ndarray) -> dict[str, float]:
    if values_s.size == 0:
        return {"p50": float("nan"), "p99": float("nan"), "max": float("nan")}
    v = 1e3 * values_s
    return {"p50": float(np.percentile(v, 50)), "p99": float(np.percentile(v, 99)),
            "max": float(v.max())}


def per_state(log: dict) -> dict[str, dict]:
    """Period, jitter and work statistics of the loop ticks, overall and per state."""
    t, sched = log["t"], log["t_scheduled"]
    work, state = log["work_s"].astype(float), log["runner_state"]
    period = np.diff(t, prepend=np.nan)
    out = {}
    for name, mask in [("all", np.ones(len(t), bool))] + [
        (s.name, state == int(s)) for s in RunnerState
    ]:
        m = mask & np.isfinite(period)
        out[name] = {
            "ticks": int(mask.sum()),
            "period_ms": stats_ms(period[m]),
            "jitter_ms": stats_ms((t - sched)[mask]),
            "work_ms": stats_ms(work[mask]),
        }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="runner duration, s")
    parser.add_argument("--json", default=None, help="write the results as JSON here")
    args = parser.parse_args()

    emulator = subprocess.Popen(
        [sys.executable, "-m", "proprio_safe.cli", "go1", "emulate", "--port", "0",
         "--seconds", str(args.seconds + 30.0)],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    assert emulator.stdout is not None
    banner = emulator.stdout.readline().strip()  # printed once the socket is bound
    print(banner)
    port = served_port(banner)
    config = RunnerConfig()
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
    emu_summary = json.loads(out[out.index("{"):])
    main_ticks = log["loop_tick"] < result.ticks  # without the shutdown ticks
    table = per_state({k: v[main_ticks] for k, v in log.items() if k != "meta"})
    timing = result.timing
    print(f"\nrunner loop over {result.ticks} ticks ({args.seconds:g} s), exit: "
          f"{result.exit_reason}; overruns {timing.overruns}, missed deadlines {timing.missed}")
    print(f"{'state':12s} {'ticks':>6s} | {'period ms':^23s} | {'jitter ms':^23s} | "
          f"{'work ms':^23s}")
    print(f"{'':12s} {'':6s} | {'p50':>7s} {'p99':>7s} {'max':>7s} | {'p50':>7s} {'p99':>7s} "
          f"{'max':>7s} | {'p50':>7s} {'p99':>7s} {'max':>7s}")
    for name, row in table.items():
        if not row["ticks"]:
            continue
        cells = " | ".join(
            " ".join(f"{row[k][s]:7.3f}" for s in ("p50", "p99", "max"))
            for k in ("period_ms", "jitter_ms", "work_ms")
        )
        print(f"{name:12s} {row['ticks']:6d} | {cells}")
    et = emu_summary.get("timing", {})
    if et:
        print(f"emulator loop: period p50 {et['period_ms']['p50']:.3f} p99 "
              f"{et['period_ms']['p99']:.3f} max {et['period_ms']['max']:.3f} ms; work p99 "
              f"{et['work_ms']['p99']:.3f} ms; overruns {et['overruns']}")
    c = result.counters
    print(f"link: sent {c.sent}, accepted {c.accepted}, lost {c.lost}, duplicated "
          f"{c.duplicated}, stale {c.stale}")
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} "
          f"{load[2]:.2f}, Python {platform.python_version()}")
    if args.json:
        Path(args.json).write_text(json.dumps({
            "seconds": args.seconds,
            "exit_reason": result.exit_reason,
            "runner": timing.as_dict(),
            "per_state": table,
            "emulator": emu_summary,
            "link": {"sent": c.sent, "accepted": c.accepted, "lost": c.lost},
            "machine": {"cpus": os.cpu_count(), "load_average": list(load),
                        "python": platform.python_version(), "platform": platform.platform()},
        }, indent=2, default=str) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
