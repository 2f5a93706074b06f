"""Closed-loop real-time factor of `walk` (MuJoCo simulation + the controller on one core) and
where the wall time goes.

Cases: flat ground on estimates, flat ground on truth, paper_slopes on estimates; each run with
every MPC execution mode of ``--mpc`` (``sync``, ``async`` or both, the ``[mpc] execution``
setting). Per run, the share of the walk's wall time spent in

- ``mpc``: the MPC solves, from the controller's solve times (on the solver thread in
  ``async`` mode, so it may overlap the rest and the shares then sum to more than 100 %);
- ``ctrl``: the rest of ``Controller.step`` (estimator, gait, leg control, bindings);
- ``mujoco``: ``mj_step`` / ``mj_step2`` / ``mj_forward``;
- ``glue``: everything else (the simulator adapter's Python: motor law, sensor model, fall
  check; truth sampling and scoring; the walk loop).

Prints a table and writes JSON (``--json PATH``). Target: real-time factor >= 5x. The timers
add two clock reads per timed call (< 1 us each), counted in the timed part.

``--baseline NAME=PYTHONPATH`` (repeatable) runs the same walks on other source trees (e.g. a
clean checkout of main, or an older commit, each with its ``_core`` extension), each walk in a
subprocess of its own, in rounds that alternate the trees walk by walk so that all see the same
machine load; the table then gives each tree's RTF and shares (median over ``--rounds``) and
every tree's RTF ratio to this one's. A tree whose build lacks an MPC mode is skipped for it.

Run: ``python benches/bench_walk.py --seconds 20 --mpc sync,async --json walk.json``, or
``python benches/bench_walk.py --seconds 10 --cases paper_slopes --rounds 3 --baseline
main=/path/to/main/python``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import subprocess
import sys
import time
from contextlib import contextmanager
from typing import Any, Iterator, Optional

import mujoco
import numpy as np

# The walks of the table: scene, forward speed (m/s), state source. Imports of proprio_safe are
# deferred so that a baseline tree of another layout runs this file as its worker.
CASES = (
    ("flat", 0.5, "estimate"),
    ("flat", 0.5, "truth"),
    ("paper_slopes", 0.4, "estimate"),
)
MPC_MODES = ("sync", "async")
TIMED_MUJOCO = ("mj_step", "mj_step2", "mj_forward")


class _Clock:
    """Accumulated wall time of the timed calls of one run, s."""

    def __init__(self) -> None:
        self.controller_s = 0.0
        self.mujoco_s = 0.0
        self.controller: Any = None  # the walk's controller, for its solve times


class _TimedMujoco:
    """Stands in for the ``mujoco`` module inside the simulator adapter: the physics calls are
    timed, everything else is MuJoCo's own."""

    def __init__(self, clock: _Clock) -> None:
        for name in TIMED_MUJOCO:
            setattr(self, name, self._timed(getattr(mujoco, name), clock))

    @staticmethod
    def _timed(fn: Any, clock: _Clock) -> Any:
        def call(*args: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return fn(*args)
            finally:
                clock.mujoco_s += time.perf_counter() - t0

        return call

    def __getattr__(self, name: str) -> Any:
        # kept on first use: the adapter's untimed per-tick calls (mj_checkPos, ...) then cost
        # what they cost without the bench
        value = getattr(mujoco, name)
        setattr(self, name, value)
        return value


def _timed_controller(clock: _Clock) -> type:
    from proprio_safe.controller import Controller

    class TimedController(Controller):  # type: ignore[misc, valid-type]
        def step(self, *args: Any, **kwargs: Any) -> Any:
            clock.controller = self
            t0 = time.perf_counter()
            try:
                return super().step(*args, **kwargs)
            finally:
                clock.controller_s += time.perf_counter() - t0

    return TimedController


@contextmanager
def timed(clock: _Clock) -> Iterator[None]:
    """Times Controller.step and MuJoCo's physics calls of the walks run inside."""
    from proprio_safe.experiments import walk as walk_module
    from proprio_safe.sim import go1sim as go1sim_module

    saved = (walk_module.Controller, go1sim_module.mujoco)
    walk_module.Controller = _timed_controller(clock)  # type: ignore[misc]
    go1sim_module.mujoco = _TimedMujoco(clock)  # type: ignore[assignment]
    try:
        yield
    finally:
        walk_module.Controller, go1sim_module.mujoco = saved  # type: ignore[misc]


def config_for(source: str, mode: str, latency_ticks: Optional[int] = None) -> Any:
    """The controller configuration of a case: state source and MPC execution mode
    (``[mpc] execution``). ``sync`` solves inline; ``async`` solves on the controller's solver
    thread with the deterministic latency ``latency_ticks`` (tick k + d applies the solution
    of tick k: a simulation runs faster than real time, so the real-time mode would see
    solutions far older, in simulated time, than a robot would)."""
    from proprio_safe.config import ControllerConfig

    cfg = ControllerConfig(state_source=source)
    mpc_fields = {f.name for f in dataclasses.fields(cfg.mpc)}
    if "execution" not in mpc_fields:
        if mode == "sync":
            return cfg  # a build without the setting solves inline, which is "sync"
        raise ModeUnavailableError(
            f"--mpc {mode}: this build's MpcConfig has no 'execution' setting (only sync)"
        )
    latency = None if mode == "sync" else latency_ticks
    return dataclasses.replace(
        cfg, mpc=dataclasses.replace(cfg.mpc, execution=mode, latency_ticks=latency)
    )


class ModeUnavailableError(Exception):
    """The tree's build has no such MPC execution mode."""


def run_case(scene: str, vx: float, source: str, mode: str, seconds: float,
             latency_ticks: Optional[int] = None) -> dict[str, Any]:
    """One timed walk; the row of the table and the JSON."""
    from proprio_safe.controller import Command
    from proprio_safe.experiments.walk import run_walk

    clock = _Clock()
    with timed(clock):
        t0 = time.perf_counter()
        r = run_walk(scene, command=Command(vx=vx), seconds=seconds,
                     config=config_for(source, mode, latency_ticks))
        total = time.perf_counter() - t0
    wall = r["sim_time_s"] / r["realtime_factor"]  # the tick loop's wall time
    solves = r["mpc_solve_ms"]
    mpc_s = 1e-3 * float(np.sum(clock.controller.solve_times_ms()))
    inline_mpc = mpc_s if mode == "sync" else 0.0
    shares = {
        "mpc": mpc_s / wall,
        "ctrl": max(clock.controller_s - inline_mpc, 0.0) / wall,
        "mujoco": clock.mujoco_s / wall,
        "glue": max(wall - clock.controller_s - clock.mujoco_s, 0.0) / wall,
    }
    return {
        "scene": scene,
        "state_source": source,
        "mpc_execution": mode,
        "mpc_latency_ticks": latency_ticks if mode == "async" else None,
        "sim_time_s": r["sim_time_s"],
        "loop_wall_s": wall,
        "setup_and_scoring_wall_s": total - wall,
        "realtime_factor": r["realtime_factor"],
        "wall_share": shares,
        # the glue's wall time per tick, and in units of MuJoCo's (the same calls in every
        # tree, so this ratio cancels most of the machine's load)
        "glue_us_per_tick": 1e6 * shares["glue"] * wall / max(r["sim_time_s"] / 0.002, 1.0),
        "glue_over_mujoco": shares["glue"] / shares["mujoco"] if shares["mujoco"] else None,
        "mpc_solve_ms": solves,
        "fell": r["fell"],
    }


def _latency_for(median_solve_ms: Optional[float]) -> int:
    """async: ceil(median solve / 2 ms) of the case's sync run, else 3 ticks."""
    if not median_solve_ms or not math.isfinite(median_solve_ms):
        return 3
    from proprio_safe.controller import latency_ticks_for

    return int(latency_ticks_for(1e-3 * median_solve_ms))


def _run_in_tree(pythonpath: str, case: int, mode: str, seconds: float,
                 latency: Optional[int]) -> Optional[dict[str, Any]]:
    """One walk of ``CASES[case]`` on the tree at ``pythonpath``, in a subprocess; None when the
    tree's build lacks ``mode``."""
    cmd = [sys.executable, os.path.abspath(__file__), "--worker", str(case), "--mpc", mode,
           "--seconds", str(seconds)]
    if latency is not None:
        cmd += ["--latency-ticks", str(latency)]
    proc = subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=pythonpath),
                          capture_output=True, text=True)
    if proc.returncode == 3:
        return None
    if proc.returncode:
        raise RuntimeError(f"the walk on {pythonpath} failed:\n{proc.stderr}")
    return json.loads(proc.stdout)


def _worker(case: int, mode: str, seconds: float, latency: Optional[int]) -> int:
    scene, vx, source = CASES[case]
    try:
        row = run_case(scene, vx, source, mode, seconds, latency)
    except ModeUnavailableError:
        return 3
    json.dump(row, sys.stdout, allow_nan=True)
    return 0


def _row_line(name: str, row: dict[str, Any], label: str) -> str:
    s = row["wall_share"]
    return (
        f"{row['scene']:13s} {row['state_source']:9s} {label:8s} {name:8s} "
        f"{row['sim_time_s']:6.1f} {row['realtime_factor']:6.2f} {100 * s['mpc']:5.1f} "
        f"{100 * s['ctrl']:5.1f} {100 * s['mujoco']:5.1f} {100 * s['glue']:5.1f} "
        f"{row['mpc_solve_ms']['median']:10.3f} {row['mpc_solve_ms']['p99']:7.3f}"
        + ("  FELL" if row["fell"] else "")
    )


def _median_row(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The row of the median RTF, with the median RTF and shares over ``rows``."""
    rtf = [r["realtime_factor"] for r in rows]
    out = dict(sorted(rows, key=lambda r: r["realtime_factor"])[len(rows) // 2])
    out["realtime_factor"] = float(np.median(rtf))
    out["realtime_factor_runs"] = rtf
    out["wall_share"] = {k: float(np.median([r["wall_share"][k] for r in rows]))
                         for k in rows[0]["wall_share"]}
    out["fell"] = any(r["fell"] for r in rows)
    ratios = [r["glue_over_mujoco"] for r in rows if r.get("glue_over_mujoco") is not None]
    out["glue_over_mujoco"] = float(np.median(ratios)) if ratios else None
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated time per run, s")
    parser.add_argument("--mpc", default="sync",
                        help="comma-separated MPC execution modes to run: sync, async")
    parser.add_argument("--latency-ticks", type=int, default=None,
                        help="async: solution of tick k applied from tick k + D (default: "
                             "ceil(median solve / 2 ms) of the case's sync run, else 3)")
    parser.add_argument("--cases", default=None,
                        help="comma-separated scenes of the cases to run (default: all)")
    parser.add_argument("--baseline", action="append", default=[], metavar="NAME=PYTHONPATH",
                        help="another source tree to run alternately with this one")
    parser.add_argument("--rounds", type=int, default=1,
                        help="with --baseline: alternating rounds per tree and walk")
    parser.add_argument("--json", default="target/bench/walk.json")
    parser.add_argument("--worker", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    modes = [m.strip() for m in args.mpc.split(",") if m.strip()]
    if args.worker is not None:
        return _worker(args.worker, modes[0], args.seconds, args.latency_ticks)
    bad = [m for m in modes if m not in MPC_MODES]
    if not modes or bad:
        parser.error(f"--mpc: {args.mpc!r} (expected a comma-separated list of {MPC_MODES})")
    scenes = None if args.cases is None else {c.strip() for c in args.cases.split(",")}
    cases = [i for i, c in enumerate(CASES) if scenes is None or c[0] in scenes]
    if not cases:
        parser.error(f"--cases: {args.cases!r} (expected some of {sorted({c[0] for c in CASES})})")
    trees: dict[str, Optional[str]] = {"this": None}
    for spec in args.baseline:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path or name == "this":
            parser.error(f"--baseline: {spec!r} (expected NAME=PYTHONPATH, NAME not 'this')")
        trees[name] = path
    for mode in modes:
        config_for("estimate", mode, 3)  # refuse a mode this build lacks before running anything
    here = os.environ.get("PYTHONPATH") or os.path.join(
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "python")
    rows: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    sync_solve_ms: dict[tuple[str, int], float] = {}
    rounds = args.rounds if len(trees) > 1 else 1
    print(
        f"{'scene':13s} {'state':9s} {'mpc':8s} {'tree':8s} {'sim s':>6s} {'RTF':>6s} "
        f"{'mpc%':>5s} {'ctrl%':>5s} {'mujo%':>5s} {'glue%':>5s} "
        f"{'MPC med ms':>10s} {'p99 ms':>7s}"
    )
    for k in range(rounds):
        for mode in modes:
            for case in cases:
                for name, path in trees.items():
                    latency = args.latency_ticks
                    if mode == "async" and latency is None:
                        latency = _latency_for(sync_solve_ms.get((name, case)))
                    if path is None and len(trees) > 1:  # every tree in a subprocess alike
                        row = _run_in_tree(here, case, mode, args.seconds, latency)
                    elif path is None:
                        scene, vx, source = CASES[case]
                        row: Optional[dict[str, Any]] = run_case(scene, vx, source, mode,
                                                                 args.seconds, latency)
                    else:
                        row = _run_in_tree(path, case, mode, args.seconds, latency)
                    if row is None:
                        if k == 0:
                            print(f"{CASES[case][0]:13s} {CASES[case][2]:9s} {mode:8s} "
                                  f"{name:8s} (this tree's build has no {mode} mode)")
                        continue
                    if mode == "sync":
                        sync_solve_ms.setdefault((name, case), row["mpc_solve_ms"]["median"])
                    rows.setdefault((name, case, mode), []).append(row)
                    label = mode if mode == "sync" else f"async+{latency}"
                    print(_row_line(name, row, label) + (f"  round {k + 1}" if rounds > 1 else ""))
    summary = []
    if rounds > 1 or len(trees) > 1:
        print(f"\nmedian over {rounds} alternating round(s); ratio = RTF of this tree / tree's; "
              "glue/mujoco = the glue's wall time over MuJoCo's")
    for mode in modes:
        for case in cases:
            mine = rows.get(("this", case, mode))
            for name in trees:
                got = rows.get((name, case, mode))
                if not got:
                    continue
                med = _median_row(got)
                med["tree"] = name
                if mine and name != "this":
                    med["rtf_ratio_this_over_tree"] = (
                        _median_row(mine)["realtime_factor"] / med["realtime_factor"])
                summary.append(med)
                if len(trees) > 1:
                    label = mode if mode == "sync" else f"async+{med['mpc_latency_ticks']}"
                    ratio = med.get("rtf_ratio_this_over_tree")
                    glue = med.get("glue_over_mujoco")
                    print(_row_line(name, med, label)
                          + (f"  glue/mujoco {glue:4.2f}" if glue is not None else "")
                          + (f"  ratio {ratio:5.2f}" if ratio is not None else ""))
    print("target: real-time factor >= 5x (one core; other load on the machine lowers it)")
    out = {
        "bench": "walk_realtime_factor",
        "seconds": args.seconds,
        "rounds": rounds,
        "trees": {name: path or "this" for name, path in trees.items()},
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
        "rows": summary,
    }
    from proprio_safe.jsonio import write_json

    write_json(args.json, out, non_finite="null")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
