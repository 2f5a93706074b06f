"""Per-tick cost of the onboard runner's Python loop, stage by stage, old tree vs new in one run.

The runner (:class:`~proprio_safe.go1.runner.onboard.OnboardRunner`, async MPC, logging on)
runs tick by tick against a lock-step emulator in its own process (``proprio-safe go1 emulate
--lockstep``: one physics tick per command). The runner's link is connected to a relay socket
of the harness, which forwards the command to the emulator after ``_tick`` returns and the
reply back, so neither the emulator's physics nor its wake-up overlaps the measured tick. The
runner's clock is simulated (tick k at k * 2 ms), so the stand-up, the route and the watchdog
see a 500 Hz loop however slow the machine is.

Each tick is timed as a whole and per stage, by wrapping, on the runner's instances:
``recv`` (``Go1Connection.recv_latest``: socket + LowState decode), ``step``
(``Controller.step``), ``status`` (``Controller.status``), ``safety``
(``CommandSafety.check``), ``send`` (``Go1Connection.send``: LowCmd encode + socket), ``log``
(``OnboardRunner._write_log``); ``other`` is the rest of ``_tick``. Ticks are grouped by kind:
STAND_UP, WALK ticks where the MPC solve counter moved (``walk_mpc``) and the other WALK
ticks (``walk``).

``--baseline PYTHONPATH`` runs the same harness on another source tree (e.g. an unpacked
``git archive`` of main with its ``_core`` extension) in alternating rounds with this one, so
that both see the same machine load; the table gives the per-stage p50/p99 of both and their
ratio. ``--cprofile PATH`` writes a cProfile of the WALK ticks of this tree.

Run: ``python benches/bench_runner_tick.py --walk-ticks 3000 --baseline /tmp/base/python``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

STAGES = ("recv", "step", "status", "safety", "send", "log")
KINDS = ("stand_up", "walk", "walk_mpc")
DT = 0.002


def _timed(fn: Callable[..., Any], acc: np.ndarray, i: int) -> Callable[..., Any]:
    clock = time.perf_counter

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t = clock()
        try:
            return fn(*args, **kwargs)
        finally:
            acc[i] += clock() - t

    return wrapper


def worker(walk_ticks: int, cprofile: str | None) -> dict[str, Any]:
    """Runs the harness in this process (on whatever ``proprio_safe`` it imports)."""
    from proprio_safe.controller import Command
    from proprio_safe.go1.link.connection import Go1Connection
    from proprio_safe.go1.logs.log import read_log
    from proprio_safe.go1.runner.config import RunnerConfig
    from proprio_safe.go1.runner.onboard import OnboardRunner, RunnerState
    from proprio_safe.route import Route

    config = RunnerConfig(mpc_execution="async")
    stand_ticks = round((config.stand_duration_s + config.stand_settle_s) / DT) + 2
    n = stand_ticks + walk_ticks
    acc = np.zeros(len(STAGES))
    stages = np.zeros((n, len(STAGES)))
    total = np.zeros(n)
    profiler = None
    if cprofile:
        import cProfile

        profiler = cProfile.Profile()
    emulator = subprocess.Popen(
        [sys.executable, "-m", "proprio_safe.cli", "go1", "emulate", "--port", "0", "--lockstep",
         "--pose", "stand"],
        stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
    )
    assert emulator.stdout is not None
    port = int(emulator.stdout.readline().split("udp://", 1)[1].split()[0].rsplit(":", 1)[1])
    relay = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    relay.bind(("127.0.0.1", 0))
    relay.settimeout(5.0)
    with tempfile.TemporaryDirectory() as tmp, Go1Connection(
        "127.0.0.1", relay.getsockname()[1], 0, local_ip="127.0.0.1"
    ) as conn:
        runner_address = conn.local_address
        log_path = Path(tmp) / "tick.log"
        route = Route.constant(Command(vx=0.3), 10.0 * n * DT)
        runner = OnboardRunner(conn, config, route=route, remote=False, log=log_path)
        conn.recv_latest = _timed(conn.recv_latest, acc, 0)  # type: ignore[method-assign]
        ctl = runner._controller
        ctl.step = _timed(ctl.step, acc, 1)  # type: ignore[method-assign]
        ctl.status = _timed(ctl.status, acc, 2)  # type: ignore[method-assign]
        runner._safety.check = _timed(runner._safety.check, acc, 3)  # type: ignore[method-assign]
        conn.send = _timed(conn.send, acc, 4)  # type: ignore[method-assign]
        runner._write_log = _timed(runner._write_log, acc, 5)  # type: ignore[method-assign]
        runner._open_log()
        gc.collect()
        gc.freeze()
        runner._gc_managed = True
        t0 = runner._t0 = time.perf_counter()
        clock = time.perf_counter
        for k in range(n):
            now = t0 + k * DT
            walking = runner.state == RunnerState.WALK
            if profiler is not None and walking:
                profiler.enable()
            acc[:] = 0.0
            t = clock()
            runner._tick(now, now)
            total[k] = clock() - t
            if profiler is not None and walking:
                profiler.disable()
            stages[k] = acc
            runner._loop_tick += 1
            if runner._final:
                break
            command = relay.recv(4096)  # this tick's command, to the emulator and back
            relay.sendto(command, ("127.0.0.1", port))
            relay.sendto(relay.recv(4096), runner_address)
        ticks = k + 1
        runner._gc_managed = False
        gc.unfreeze()
        gc.enable()
        reason = runner._damping_reason
        runner._close_log("done")
        log = read_log(log_path)
    relay.close()
    emulator.send_signal(signal.SIGINT)
    try:
        emulator.communicate(timeout=60)
    except subprocess.TimeoutExpired:  # a loaded machine: its summary does not matter here
        emulator.kill()
        emulator.communicate()
    if profiler is not None:
        profiler.dump_stats(cprofile)
    state = log["runner_state"][:ticks]
    solves = log["mpc_solves"][:ticks].astype(np.int64)
    moved = np.zeros(ticks, bool)
    moved[1:] = solves[1:] != solves[:-1]
    walk = state == int(RunnerState.WALK)
    masks = {"stand_up": state == int(RunnerState.STAND_UP), "walk": walk & ~moved,
             "walk_mpc": walk & moved}
    out: dict[str, Any] = {"ticks": ticks, "damping_reason": reason, "kinds": {}}
    for kind, mask in masks.items():
        work = total[:ticks][mask]
        st = stages[:ticks][mask]
        other = work - st.sum(axis=1)
        out["kinds"][kind] = {
            "n": int(mask.sum()),
            "samples_us": {"total": (1e6 * work).tolist(),
                           **{s: (1e6 * st[:, i]).tolist() for i, s in enumerate(STAGES)},
                           "other": (1e6 * other).tolist()},
        }
    return out


def _run_tree(pythonpath: str, walk_ticks: int) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=pythonpath)
    proc = subprocess.run(
        [sys.executable, __file__, "--worker", "--walk-ticks", str(walk_ticks)],
        env=env, capture_output=True, text=True,
    )
    if proc.returncode:
        raise RuntimeError(f"the harness on {pythonpath} failed:\n{proc.stderr}")
    return json.loads(proc.stdout)


def _merge(runs: list[dict[str, Any]]) -> dict[str, dict[str, np.ndarray]]:
    out: dict[str, dict[str, np.ndarray]] = {}
    for kind in KINDS:
        out[kind] = {}
        for stage in ("total", *STAGES, "other"):
            out[kind][stage] = np.concatenate(
                [np.asarray(r["kinds"][kind]["samples_us"][stage]) for r in runs]
            )
    return out


def _pct(v: np.ndarray, p: float) -> float:
    return float(np.percentile(v, p)) if v.size else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--walk-ticks", type=int, default=2000, help="WALK ticks per round")
    parser.add_argument("--rounds", type=int, default=2, help="alternating rounds per tree")
    parser.add_argument("--baseline", default=None,
                        help="PYTHONPATH of the tree to compare with (e.g. main's python/)")
    parser.add_argument("--cprofile", default=None, help="write a cProfile of the WALK ticks")
    parser.add_argument("--json", default=None, help="write the summary as JSON here")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker or args.cprofile:
        result = worker(args.walk_ticks, args.cprofile)
        if args.worker:
            json.dump(result, sys.stdout, allow_nan=False)
            return 0
    here = os.environ.get("PYTHONPATH", str(Path(__file__).resolve().parents[1] / "python"))
    trees = {"new": here} if args.baseline is None else {"old": args.baseline, "new": here}
    runs: dict[str, list[dict[str, Any]]] = {name: [] for name in trees}
    for _ in range(args.rounds):
        for name, path in trees.items():
            r = _run_tree(path, args.walk_ticks)
            if r["damping_reason"] is not None:
                print(f"{name}: the run ended in damping: {r['damping_reason']}")
            runs[name].append(r)
    merged = {name: _merge(rs) for name, rs in runs.items()}
    summary: dict[str, Any] = {}
    print(f"per-tick work, us (p50 / p99), {args.rounds} alternating rounds of "
          f"{args.walk_ticks} WALK ticks per tree; load {os.getloadavg()[0]:.1f}")
    for kind in KINDS:
        n = {name: merged[name][kind]["total"].size for name in trees}
        print(f"\n{kind}: ticks " + ", ".join(f"{k} {v}" for k, v in n.items()))
        head = " | ".join(f"{name:>17s}" for name in trees)
        print(f"{'stage':8s} | {head}" + (" | ratio p50  p99" if len(trees) == 2 else ""))
        summary[kind] = {}
        for stage in ("total", *STAGES, "other"):
            cells, row = [], {}
            for name in trees:
                v = merged[name][kind][stage]
                p50, p99 = _pct(v, 50), _pct(v, 99)
                row[name] = {"p50_us": p50, "p99_us": p99, "mean_us": float(v.mean())}
                cells.append(f"{p50:8.1f} {p99:8.1f}")
            line = f"{stage:8s} | " + " | ".join(cells)
            if len(trees) == 2:
                o, w = row["old"], row["new"]
                r50 = w["p50_us"] / o["p50_us"] if o["p50_us"] > 0 else float("nan")
                r99 = w["p99_us"] / o["p99_us"] if o["p99_us"] > 0 else float("nan")
                line += f" |      {r50:5.2f} {r99:5.2f}"
                row["ratio_p50"], row["ratio_p99"] = r50, r99
            print(line)
            summary[kind][stage] = row
    if args.json:
        from proprio_safe.jsonio import write_json

        write_json(args.json, {"walk_ticks": args.walk_ticks, "rounds": args.rounds,
                               "kinds": summary}, non_finite="null")
    return 0


if __name__ == "__main__":
    sys.exit(main())
