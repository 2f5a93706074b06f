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

Run: ``python benches/bench_walk.py --seconds 20 --mpc sync,async --json walk.json``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import time
from contextlib import contextmanager
from typing import Any, Iterator, Optional

import mujoco
import numpy as np

from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command, Controller, latency_ticks_for
from proprio_safe.experiments import walk as walk_module
from proprio_safe.experiments.walk import run_walk
from proprio_safe.jsonio import write_json
from proprio_safe.sim import go1sim as go1sim_module

CASES = (
    ("flat", Command(vx=0.5), "estimate"),
    ("flat", Command(vx=0.5), "truth"),
    ("paper_slopes", Command(vx=0.4), "estimate"),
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
        return getattr(mujoco, name)


def _timed_controller(clock: _Clock) -> type:
    class TimedController(Controller):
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
    saved = (walk_module.Controller, go1sim_module.mujoco)
    walk_module.Controller = _timed_controller(clock)  # type: ignore[misc]
    go1sim_module.mujoco = _TimedMujoco(clock)  # type: ignore[assignment]
    try:
        yield
    finally:
        walk_module.Controller, go1sim_module.mujoco = saved  # type: ignore[misc]


def config_for(source: str, mode: str, latency_ticks: Optional[int] = None) -> ControllerConfig:
    """The controller configuration of a case: state source and MPC execution mode
    (``[mpc] execution``). ``sync`` solves inline; ``async`` solves on the controller's solver
    thread with the deterministic latency ``latency_ticks`` (tick k + d applies the solution
    of tick k: a simulation runs faster than real time, so the real-time mode would see
    solutions far older, in simulated time, than a robot would)."""
    cfg = ControllerConfig(state_source=source)
    mpc_fields = {f.name for f in dataclasses.fields(cfg.mpc)}
    if "execution" not in mpc_fields:
        if mode == "sync":
            return cfg  # a build without the setting solves inline, which is "sync"
        raise SystemExit(
            f"--mpc {mode}: this build's MpcConfig has no 'execution' setting (only sync)"
        )
    latency = None if mode == "sync" else latency_ticks
    return dataclasses.replace(
        cfg, mpc=dataclasses.replace(cfg.mpc, execution=mode, latency_ticks=latency)
    )


def run_case(scene: str, command: Command, source: str, mode: str, seconds: float,
             latency_ticks: Optional[int] = None) -> dict[str, Any]:
    """One timed walk; the row of the table and the JSON."""
    clock = _Clock()
    with timed(clock):
        t0 = time.perf_counter()
        r = run_walk(scene, command=command, seconds=seconds,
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
        "mpc_solve_ms": solves,
        "fell": r["fell"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated time per run, s")
    parser.add_argument("--mpc", default="sync",
                        help="comma-separated MPC execution modes to run: sync, async")
    parser.add_argument("--latency-ticks", type=int, default=None,
                        help="async: solution of tick k applied from tick k + D (default: "
                             "ceil(median solve / 2 ms) of the case's sync run, else 3)")
    parser.add_argument("--json", default="target/bench/walk.json")
    args = parser.parse_args()
    modes = [m.strip() for m in args.mpc.split(",") if m.strip()]
    bad = [m for m in modes if m not in MPC_MODES]
    if not modes or bad:
        parser.error(f"--mpc: {args.mpc!r} (expected a comma-separated list of {MPC_MODES})")
    for mode in modes:
        config_for("estimate", mode, 3)  # refuse a mode this build lacks before running anything
    rows = []
    sync_solve_ms: dict[tuple[str, str], float] = {}
    print(
        f"{'scene':13s} {'state':9s} {'mpc':8s} {'sim s':>6s} {'RTF':>6s} "
        f"{'mpc%':>5s} {'ctrl%':>5s} {'mujo%':>5s} {'glue%':>5s} "
        f"{'MPC med ms':>10s} {'p99 ms':>7s}"
    )
    for mode in modes:
        for scene, cmd, source in CASES:
            latency = args.latency_ticks
            if mode == "async" and latency is None:
                measured = sync_solve_ms.get((scene, source))
                latency = latency_ticks_for(1e-3 * measured) if measured else 3
            row = run_case(scene, cmd, source, mode, args.seconds, latency)
            if mode == "sync":
                sync_solve_ms[(scene, source)] = row["mpc_solve_ms"]["median"]
            rows.append(row)
            s = row["wall_share"]
            label = mode if mode == "sync" else f"async+{latency}"
            print(
                f"{scene:13s} {source:9s} {label:8s} {row['sim_time_s']:6.1f} "
                f"{row['realtime_factor']:6.2f} {100 * s['mpc']:5.1f} {100 * s['ctrl']:5.1f} "
                f"{100 * s['mujoco']:5.1f} {100 * s['glue']:5.1f} "
                f"{row['mpc_solve_ms']['median']:10.3f} {row['mpc_solve_ms']['p99']:7.3f}"
                + ("  FELL" if row["fell"] else "")
            )
    print("target: real-time factor >= 5x (one core; other load on the machine lowers it)")
    out = {
        "bench": "walk_realtime_factor",
        "seconds": args.seconds,
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_average": list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
        },
        "rows": rows,
    }
    write_json(args.json, out, non_finite="null")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
