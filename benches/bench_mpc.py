"""Benchmark: the same MPC QP through the Rust binding and through the Python reference.

Backends, all on the same seeded instances (N = 10, hazard and slope rows active):
- ``rust``: ``_core.Mpc.solve`` (QP updated in place, clarabel, default settings, tol 1e-7);
- ``ref clarabel``: ``mpc_reference`` QP via qpsolvers + clarabel (new problem per call, tol 1e-7);
- ``ref osqp``: the same QP via qpsolvers + osqp (eps 1e-5, polishing off).

For the references the QP assembly in NumPy ("build") and the qpsolvers call ("solve") are timed
separately. Prints a table with the ratios to the Rust time and writes JSON
(default target/bench/bench_mpc.json).

Usage: python benches/bench_mpc.py [--instances K] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from pathlib import Path

import numpy as np

from proprio_safe import _core
from proprio_safe.mpc_reference import MpcParams, build_qp, random_problem, solve_qp

BACKENDS = {
    "ref clarabel": ("clarabel", {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "tol_feas": 1e-7}),
    "ref osqp": ("osqp", {"eps_abs": 1e-5, "eps_rel": 1e-5, "polishing": False}),
}


def percentiles(samples_s: list[float]) -> dict[str, float]:
    a = np.asarray(samples_s) * 1e3
    return {
        "median_ms": float(np.median(a)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=200)
    parser.add_argument("--json", type=Path, default=Path("target/bench/bench_mpc.json"))
    args = parser.parse_args()

    mpc = _core.Mpc()
    params = MpcParams.from_config(mpc.config)
    rng = np.random.default_rng(0)
    problems = [random_problem(rng, params) for _ in range(args.instances)]
    for p in problems[:10]:  # warm-up
        mpc.solve(**p.solve_kwargs())

    # "call" is the Python call (conversions + update + solve); "solve" is the update + solve
    # time the Rust core measures itself.
    rust_call, rust_core, rust_iters, rust_forces = [], [], [], []
    for p in problems:
        t0 = time.perf_counter()
        out = mpc.solve(**p.solve_kwargs())
        rust_call.append(time.perf_counter() - t0)
        rust_core.append(out["solve_time_s"])
        rust_iters.append(out["iterations"])
        rust_forces.append(out["forces"])
    rows: dict[str, dict] = {
        "rust": {
            "call": percentiles(rust_call),
            "solve": percentiles(rust_core),
            "mean_iterations": float(np.mean(rust_iters)),
        }
    }

    for name, (solver, opts) in BACKENDS.items():
        build, solve, diffs, failed = [], [], [], 0
        for p, f_rust in zip(problems, rust_forces):
            t0 = time.perf_counter()
            qp = build_qp(params, p)
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = solve_qp(qp, params, p.x0, solver, **opts)
            t2 = time.perf_counter()
            build.append(t1 - t0)
            solve.append(t2 - t1)
            if sol is None:
                failed += 1
                continue
            diffs.append(np.linalg.norm(sol.forces - f_rust) / max(np.linalg.norm(sol.forces), 1))
        rows[name] = {
            "build": percentiles(build),
            "solve": percentiles(solve),
            "call": percentiles([b + s for b, s in zip(build, solve)]),
            "failed": failed,
            "max_force_diff_to_rust": float(max(diffs)) if diffs else None,
        }

    base = rows["rust"]["call"]["median_ms"]
    base_solve = rows["rust"]["solve"]["median_ms"]
    print(f"MPC QP, N = 10, {args.instances} seeded instances; times in ms (median / p99 / max)")
    header = f"{'backend':<14} {'call (build+solve)':>24} {'solve only':>24} {'x rust call':>11}"
    print(header + f" {'x rust solve':>12} {'failed':>6} {'max |df|':>9}")
    for name, r in rows.items():
        call, solve = r["call"], r["solve"]
        fmt = "{median_ms:7.3f} /{p99_ms:7.3f} /{max_ms:7.3f}"
        diff = r.get("max_force_diff_to_rust")
        print(
            f"{name:<14} {fmt.format(**call):>24} {fmt.format(**solve):>24} "
            f"{call['median_ms'] / base:>11.1f} {solve['median_ms'] / base_solve:>12.1f} "
            f"{r.get('failed', 0):>6} {'' if diff is None else f'{diff:.1e}':>9}"
        )
    print(f"rust mean iterations {rows['rust']['mean_iterations']:.2f}")
    for name in BACKENDS:
        rows[name]["ratio_call_to_rust"] = rows[name]["call"]["median_ms"] / base
        rows[name]["ratio_solve_to_rust"] = rows[name]["solve"]["median_ms"] / base_solve
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(
        json.dumps({"benchmark": "bench_mpc", "instances": args.instances, "rows": rows}, indent=2)
    )
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
