"""Benchmark: the same MPC QP through the Rust binding and through the Python reference.

Backends, all on the same seeded instances (N = 10, hazard and slope rows active):
- ``rust full`` / ``rust sparse`` / ``rust condensed``: ``_core.Mpc.solve`` with that
  ``formulation`` (QP updated in place, clarabel, default settings, tol 1e-7; the reduced
  formulations build one solver per contact pattern during the warm-up);
- ``ref clarabel``: ``mpc_reference`` QP via qpsolvers + clarabel (new problem per call, tol 1e-7);
- ``ref osqp``: the same QP via qpsolvers + osqp (eps 1e-5, polishing off).

For the references the QP assembly in NumPy ("build") and the qpsolvers call ("solve") are timed
separately. Prints a table with the ratios to the Rust time and writes JSON
(default target/bench/bench_mpc.json).

Usage: python benches/bench_mpc.py [--instances K] [--json PATH]
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from proprio_safe import _core
from proprio_safe.jsonio import write_json
from proprio_safe.mpc_reference import MpcParams, build_qp, random_problem, solve_qp

RUST_FORMULATIONS = ("full", "sparse", "condensed")
"""Rust formulations benchmarked (``_core.Mpc({"mpc": {"formulation": ...}})``); ratios are to
"rust full"."""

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

    params = MpcParams.of(_core.Mpc())
    rng = np.random.default_rng(0)
    problems = [random_problem(rng, params) for _ in range(args.instances)]
    warm = [random_problem(np.random.default_rng(1), params) for _ in range(40)]

    # "call" is the Python call (conversions + update + solve); "solve" is the update + solve
    # time the Rust core measures itself. The formulations alternate instance by instance.
    mpcs = {f"rust {f}": _core.Mpc({"mpc": {"formulation": f}}) for f in RUST_FORMULATIONS}
    for p in warm + problems[:40]:  # warm-up, and every pattern's solver built
        for mpc in mpcs.values():
            mpc.solve(**p.solve_kwargs())
    samples: dict[str, dict[str, list]] = {
        name: {"call": [], "solve": [], "iters": [], "forces": []} for name in mpcs
    }
    for p in problems:
        for name, mpc in mpcs.items():
            t0 = time.perf_counter()
            out = mpc.solve(**p.solve_kwargs())
            s = samples[name]
            s["call"].append(time.perf_counter() - t0)
            s["solve"].append(out["solve_time_s"])
            s["iters"].append(out["iterations"])
            s["forces"].append(out["forces"])
    rust_forces = samples["rust full"]["forces"]
    rows: dict[str, dict] = {}
    for name, s in samples.items():
        diffs = [
            np.linalg.norm(f - g) / max(np.linalg.norm(g), 1)
            for f, g in zip(s["forces"], rust_forces)
        ]
        rows[name] = {
            "call": percentiles(s["call"]),
            "solve": percentiles(s["solve"]),
            "mean_iterations": float(np.mean(s["iters"])),
            "max_force_diff_to_rust": float(max(diffs)),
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

    base = rows["rust full"]["call"]["median_ms"]
    base_solve = rows["rust full"]["solve"]["median_ms"]
    print(f"MPC QP, N = 10, {args.instances} seeded instances; times in ms (median / p99 / max)")
    header = f"{'backend':<15} {'call (build+solve)':>24} {'solve only':>24} {'x full call':>11}"
    print(header + f" {'x full solve':>12} {'failed':>6} {'max |df|':>9} {'iter':>6}")
    for name, r in rows.items():
        call, solve = r["call"], r["solve"]
        fmt = "{median_ms:7.3f} /{p99_ms:7.3f} /{max_ms:7.3f}"
        diff = r.get("max_force_diff_to_rust")
        iters = r.get("mean_iterations")
        print(
            f"{name:<15} {fmt.format(**call):>24} {fmt.format(**solve):>24} "
            f"{call['median_ms'] / base:>11.2f} {solve['median_ms'] / base_solve:>12.2f} "
            f"{r.get('failed', 0):>6} {'' if diff is None else f'{diff:.1e}':>9} "
            f"{'' if iters is None else f'{iters:.2f}':>6}"
        )
    for name in rows:
        rows[name]["ratio_call_to_rust"] = rows[name]["call"]["median_ms"] / base
        rows[name]["ratio_solve_to_rust"] = rows[name]["solve"]["median_ms"] / base_solve
    write_json(args.json, {"benchmark": "bench_mpc", "instances": args.instances, "rows": rows},
               non_finite="null")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
