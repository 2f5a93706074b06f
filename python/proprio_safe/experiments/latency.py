"""The acceptance walks under the MPC latency of this machine (issue 9, closed-loop acceptance).

1. Measure: a short sync walk (:data:`MEASURE_SCENE` at :data:`MEASURE_VX_MPS`,
   :data:`MEASURE_SECONDS`) gives the MPC solve time's median and p99 on this machine
   (``run_walk``'s ``mpc_solve_ms``), unless a latency is given.
2. Derive the latency d = :func:`~proprio_safe.controller.latency_ticks_for` (p99 by default, or
   the median): the number of 2 ms ticks that covers one solve.
3. Re-run every locomotion acceptance walk of issue 3 and the ten cliff runs of issue 5
   (:mod:`~proprio_safe.experiments.acceptance`) with ``mpc.execution = "async"`` and
   ``mpc.latency_ticks = d``: the solution built from the state of tick k is applied from tick
   k + d on (docs/async_mpc.md), so each walk reproduces the delay the robot would see, bit for
   bit, whatever the load of the machine running it.
4. Score each walk against the same bounds as the tests (:func:`acceptance.score_walk`,
   :func:`acceptance.score_cliff`); it passes when every check does.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
import tempfile
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any, Optional, Sequence

from ..config import ControllerConfig
from ..controller import Command, latency_ticks_for
from ..sim.go1sim import Go1Sim
from .acceptance import CLIFF_RUNS, LOCOMOTION_WALKS, WalkCase, score_cliff, score_walk
from .counters import status_counters

#: The measuring walk: a sync trot on flat ground (the MPC's usual load), s and m/s.
MEASURE_SCENE = "flat"
MEASURE_VX_MPS = 0.5
MEASURE_SECONDS = 6.0
MEASURE_SEED = 0
#: The control period of the walks (``run_walk``'s simulator keeps Go1Sim's default), s.
CONTROL_DT_S: float = inspect.signature(Go1Sim).parameters["control_dt"].default
#: Which solve-time statistic sets d by default.
STATISTICS = ("p99", "median")

#: Status keys of the async MPC reported per walk (docs/async_mpc.md, Diagnostics).
ASYNC_STATUS = ("mpc_execution", "mpc_latency_ticks", "mpc_problems", "mpc_dropped_problems",
                "mpc_stale_count", "mpc_fallback_count", "mpc_failures")


def with_latency(config: ControllerConfig, latency_ticks: int) -> ControllerConfig:
    """``config`` with the MPC solved on its thread and each solution applied
    ``latency_ticks`` control ticks after the state it was computed from."""
    return config.replace(mpc=dataclasses.replace(config.mpc, execution="async",
                                                  latency_ticks=int(latency_ticks)))


def measure_solve_time(seconds: float = MEASURE_SECONDS, seed: int = MEASURE_SEED
                       ) -> dict[str, Any]:
    """The MPC solve time of a sync walk on this machine: ``{"median_ms", "p99_ms", "max_ms",
    "count", "scene", "vx_mps", "seconds", "realtime_factor", "fell"}`` (ms of wall time as the
    core measures each solve)."""
    from .walk import run_walk

    base = ControllerConfig()
    cfg = base.replace(mpc=dataclasses.replace(base.mpc, execution="sync", latency_ticks=None))
    result = run_walk(MEASURE_SCENE, command=Command(vx=MEASURE_VX_MPS), seconds=seconds,
                      seed=seed, config=cfg)
    solve = result["mpc_solve_ms"]
    return {"median_ms": solve["median"], "p99_ms": solve["p99"], "max_ms": solve["max"],
            "count": solve["count"], "scene": MEASURE_SCENE, "vx_mps": MEASURE_VX_MPS,
            "seconds": seconds, "realtime_factor": result["realtime_factor"],
            "fell": result["fell"]}


def _row(name: str, kind: str, result: dict[str, Any], checks: dict[str, Any],
         held: dict[str, Any]) -> dict[str, Any]:
    status = held["controller"].status()
    d = status.to_dict()
    return {
        "name": name, "kind": kind, "scene": result["scene"], "seed": result["seed"],
        "seconds": result["sim_time_s"], "fell": result["fell"],
        "fell_at_s": result["fell_at_s"], "mean_velocity": result["mean_velocity"],
        "base_height_mean_m": result["base_height_mean_m"],
        "final_position": result["final_position"], "mpc_solve_ms": result["mpc_solve_ms"],
        "realtime_factor": result["realtime_factor"],
        "async": {k: d[k] for k in ASYNC_STATUS if k in d},
        "counters": status_counters(status),
        "checks": checks, "passed": all(c["passed"] for c in checks.values()),
    }


def _keep_status(held: dict[str, Any]) -> Any:
    def keep(_sim: Any, controller: Any) -> None:
        held["controller"] = controller

    return keep


def run_walk_case(case: WalkCase, latency_ticks: int,
                  foreign_model: Optional[str] = None) -> dict[str, Any]:
    """One issue-3 walk with the latency, scored. ``foreign_model``: the MJCF path of the
    foreign walk (required when ``case.foreign``)."""
    from .walk import run_walk

    if case.foreign and foreign_model is None:
        raise ValueError(f"foreign_model: None for the walk {case.name!r} (expected an MJCF path)")
    held: dict[str, Any] = {}
    vx, vy, wz = case.command
    result = run_walk(case.scene, command=Command(vx=vx, vy=vy, yaw_rate=wz),
                      seconds=case.seconds, seed=case.seed,
                      config=with_latency(ControllerConfig(), latency_ticks),
                      model_path=foreign_model if case.foreign else None,
                      frame_callback=_keep_status(held), frame_every=2**31 - 1)
    return _row(case.name, case.kind, result, score_walk(case, result), held)


def run_cliff_case(seed: int, heading_deg: float, latency_ticks: int) -> dict[str, Any]:
    """One issue-5 cliff run (CBFs on, the paper's safety preset) with the latency, scored."""
    from .safety import paper_config, run_cliff

    held: dict[str, Any] = {}
    result = run_cliff(seed, cbf=True, heading_deg=heading_deg,
                       config=with_latency(paper_config(), latency_ticks),
                       frame_callback=_keep_status(held), frame_every=2**31 - 1)
    name = f"cliff seed {seed} {heading_deg:+.0f} deg"
    row = _row(name, "cliff", result, score_cliff(result), held)
    row["heading_deg"] = heading_deg
    row["fell_phase"] = result["cliff"]["fell_phase"]
    return row


def _run_job(job: tuple) -> dict[str, Any]:
    if job[0] == "walk":
        _, case, d, path = job
        return run_walk_case(case, d, path)
    _, seed, heading, d = job
    return run_cliff_case(seed, heading, d)


def run_latency_experiment(
    *,
    latency_ticks: Optional[int] = None,
    statistic: str = "p99",
    measure_seconds: float = MEASURE_SECONDS,
    jobs: int = 2,
    walks: Sequence[WalkCase] = LOCOMOTION_WALKS,
    cliff_runs: Sequence[tuple[int, float]] = tuple(CLIFF_RUNS),
    foreign_model: Optional[str | os.PathLike[str]] = None,
) -> dict[str, Any]:
    """Measures the solve time (unless ``latency_ticks`` is given), derives d and runs every
    walk and cliff run with the async MPC at that latency (see the module docs).

    Args:
        latency_ticks: d in control ticks; None measures it.
        statistic: "p99" or "median" of the measured solve time sets d.
        measure_seconds: simulated time of the measuring walk, s.
        jobs: walks run in parallel processes (1: in this process).
        walks, cliff_runs: subsets of :data:`acceptance.LOCOMOTION_WALKS` and
            :data:`acceptance.CLIFF_RUNS` ((seed, heading deg) pairs).
        foreign_model: the foreign Go1 MJCF (default: the package's soft-foot Go1,
            :mod:`proprio_safe.sim.foreign_model`, written to a temporary file).

    Returns:
        ``measurement`` (None when d was given), ``statistic``, ``latency_ticks``,
        ``latency_s``, ``rows`` (one per walk: metrics, async counters, ``checks``,
        ``passed``) and ``acceptance`` (one check per walk, keyed by its name).

    Raises:
        ValueError: a bad ``statistic``, ``jobs`` or ``latency_ticks``.
    """
    if statistic not in STATISTICS:
        raise ValueError(f"statistic: {statistic!r} (expected {' or '.join(STATISTICS)})")
    if jobs < 1:
        raise ValueError(f"jobs: {jobs!r} (expected an integer >= 1)")
    dt = CONTROL_DT_S
    measurement = None
    if latency_ticks is None:
        measurement = measure_solve_time(measure_seconds)
        solve_ms = measurement[f"{statistic}_ms"]
        if not math.isfinite(solve_ms):
            raise ValueError(f"measurement: no MPC solve timed in {measure_seconds} s")
        latency_ticks = latency_ticks_for(solve_ms * 1e-3, dt)
    if isinstance(latency_ticks, bool) or not isinstance(latency_ticks, int) or latency_ticks < 0:
        raise ValueError(f"latency_ticks: {latency_ticks!r} (expected an integer >= 0)")
    # the config validates d against the horizon, here rather than in every worker
    with_latency(ControllerConfig(), latency_ticks).validate()
    from tqdm import tqdm

    with tempfile.TemporaryDirectory() as tmp:
        foreign_path: Optional[str] = None
        if any(w.foreign for w in walks):
            if foreign_model is None:
                from ..sim.foreign_model import write_menagerie_like_mjcf

                foreign_path = str(write_menagerie_like_mjcf(os.path.join(tmp, "go1_soft.xml")))
            else:
                foreign_path = os.fspath(foreign_model)
                if not os.path.isfile(foreign_path):
                    raise FileNotFoundError(f"foreign_model: {foreign_path!r} is not a file")
        todo: list[tuple] = [("walk", w, latency_ticks, foreign_path) for w in walks]
        todo += [("cliff", s, h, latency_ticks) for s, h in cliff_runs]
        if jobs == 1:
            # disable=None: a bar on a terminal only (a redirected log gets no frames)
            rows = [_run_job(j) for j in tqdm(todo, unit="walk", leave=False, disable=None)]
        else:
            with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) as pool:
                rows = list(tqdm(pool.map(_run_job, todo), total=len(todo), unit="walk",
                                 leave=False, disable=None))
    acceptance = {
        r["name"]: {"value": [k for k, c in r["checks"].items() if not c["passed"]],
                    "target": [], "op": "failed checks ==", "passed": r["passed"]}
        for r in rows
    }
    return {"experiment": "latency", "measurement": measurement, "statistic": statistic,
            "dt_s": dt, "latency_ticks": latency_ticks, "latency_s": latency_ticks * dt,
            "rows": rows, "acceptance": acceptance}


def _f(v: Any, digits: int = 2) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{v:.{digits}f}"


def format_table(results: dict[str, Any]) -> str:
    """A text table: the measurement, d, and one line per walk (failed checks named)."""
    m = results["measurement"]
    d = results["latency_ticks"]
    if m is None:
        head = f"latency d = {d} ticks ({1e3 * results['latency_s']:.0f} ms), given"
    else:
        head = (f"MPC solve on this machine (sync {m['scene']} {m['vx_mps']} m/s, "
                f"{m['seconds']:.0f} s, {m['count']} solves): median {_f(m['median_ms'])} ms, "
                f"p99 {_f(m['p99_ms'])} ms -> d = {d} ticks "
                f"({1e3 * results['latency_s']:.0f} ms, from the {results['statistic']})")
    lines = [head, "mpc.execution = async, mpc.latency_ticks = d; bounds of issues 3 and 5",
             f"{'walk':26s} {'pass':>4s} {'fell':>5s} {'vx':>6s} {'vy':>6s} {'wz':>6s} "
             f"{'h m':>6s} {'x m':>6s} {'solve ms':>8s} {'fallbk':>6s} {'stale':>5s}  failed"]
    for r in results["rows"]:
        v = r["mean_velocity"]
        a = r["async"]
        failed = ", ".join(k for k, c in r["checks"].items() if not c["passed"])
        lines.append(
            f"{r['name']:26s} {'yes' if r['passed'] else 'NO':>4s} {str(r['fell']):>5s} "
            f"{_f(v['vx'])!s:>6s} {_f(v['vy'])!s:>6s} {_f(v['wz'])!s:>6s} "
            f"{_f(r['base_height_mean_m'], 3):>6s} {_f(r['final_position'][0]):>6s} "
            f"{_f(r['mpc_solve_ms']['median']):>8s} {a.get('mpc_fallback_count', '-')!s:>6s} "
            f"{a.get('mpc_stale_count', '-')!s:>5s}  {failed}")
    passed = sum(r["passed"] for r in results["rows"])
    lines.append(f"{passed} of {len(results['rows'])} pass")
    return "\n".join(lines)
