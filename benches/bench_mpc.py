"""Benchmark: the same MPC QP through the Rust binding and through the Python reference.

Backends, all on the same instances (N = 10): ``--sequence random`` (default) unrelated seeded
instances with hazard and slope rows; ``--sequence receding`` the receding-horizon sequence of a
trot re-solved every 16 ms (``mpc_reference.receding_problem``, slope rows), solved in order as
the controller does:
- ``rust full`` / ``rust sparse`` / ``rust condensed``: ``_core.Mpc.solve`` with that
  ``formulation`` and the interior-point method only (``active_set`` off; QP updated in place,
  clarabel, default settings, tol 1e-7; the reduced formulations build one solver per contact
  pattern during the warm-up); ``rust full`` is d103821's formulation;
- ``rust default``: the controller's MPC (sparse, solved first from the predicted active set of
  the last solve, docs/mpc_qp.md);
- ``ref clarabel``: ``mpc_reference`` QP via qpsolvers + clarabel (new problem per call, tol 1e-7);
- ``ref osqp``: the same QP via qpsolvers + osqp (eps 1e-5, polishing off);
- ``--baseline NAME=PYTHONPATH`` (repeatable): another build's core (e.g. the d103821 checkout),
  loaded beside today's (``benches/common/baseline.py``) with today's QP parameters, in the same
  instance-by-instance rotation as the Rust formulations, on its own solve clock. Its forces
  must agree with ``rust full`` (:data:`AGREE_N`); the instances of each support (trot, pace,
  bound, stand) it fails or disagrees on are reported and left out of its ratio. The ratio
  ``rust sparse / NAME`` of the solve medians is the acceptance figure of issue 9 (<= 1/3,
  :data:`BASELINE_TARGET`).

For the references the QP assembly in NumPy ("build") and the qpsolvers call ("solve") are timed
separately. Prints a table with the ratios to the Rust time and writes JSON
(default target/bench/bench_mpc.json).

Usage: python benches/bench_mpc.py [--instances K] [--sequence random|receding]
       [--baseline NAME=PYTHONPATH] [--json PATH] [--baseline NAME=PYTHONPATH]
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from proprio_safe import _core
from proprio_safe.jsonio import write_json
from proprio_safe.mpc_reference import (
    MpcParams,
    build_qp,
    random_problem,
    receding_problem,
    solve_qp,
)

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common.baseline import baseline_mpc, load_baseline, parse_baseline  # noqa: E402

RUST_CASES = {
    "rust full": {"formulation": "full", "active_set": False},
    "rust sparse": {"formulation": "sparse", "active_set": False},
    "rust condensed": {"formulation": "condensed", "active_set": False},
    "rust default": {},
}
"""Rust cases benchmarked (``_core.Mpc({"mpc": ...})``): the three interior-point formulations
(``full`` is d103821's) and the default (sparse, solved first from the predicted active set,
``mpc.active_set``); ratios are to "rust full"."""

BACKENDS = {
    "ref clarabel": ("clarabel", {"tol_gap_abs": 1e-7, "tol_gap_rel": 1e-7, "tol_feas": 1e-7}),
    "ref osqp": ("osqp", {"eps_abs": 1e-5, "eps_rel": 1e-5, "polishing": False}),
}


AGREE_N = 0.5
"""A baseline agrees on an instance when its forces are within this of ``rust full``'s, N (max
over the 12 components; as benches/bench_qp_peers.py's FORCE_ATOL)."""
BASELINE_TARGET = 1.0 / 3.0
"""Issue 9: today's MPC solve median at most this fraction of the baseline formulation's."""
LEG_PAIRS = {"pace": ((0, 2), (1, 3)), "bound": ((0, 1), (2, 3))}
"""Stance pairs (legs FR, FL, RR, RL) of the line supports: one side, or one end."""


def support(contact: np.ndarray) -> str:
    """The support an instance's contact schedule (N, 4) uses: stand, pace, bound or trot."""
    c = np.asarray(contact, dtype=bool)
    if c.all():
        return "stand"
    for name, pairs in LEG_PAIRS.items():
        if any(tuple(np.flatnonzero(row)) in pairs for row in c):
            return name
    return "trot"


def percentiles(samples_s: list[float]) -> dict[str, float]:
    a = np.asarray(samples_s) * 1e3
    return {
        "median_ms": float(np.median(a)),
        "p99_ms": float(np.percentile(a, 99)),
        "max_ms": float(a.max()),
    }


def side_by_side(rows: dict[str, dict], baseline: str) -> dict:
    """Solve-time medians of today's formulations and of ``baseline`` over the instances where
    both agree with ``rust full``, their ratios, and the issue's acceptance check."""
    b = rows[baseline]
    out: dict = {"agreeing_per_support": b["agreeing_per_support"], "ratio_solve": {},
                 "median_solve_ms": {}}
    for name in RUST_CASES:
        r = rows[name]
        both = [(t, u) for t, u, a, c in zip(r["_solve"], b["_solve"], r["_agree"], b["_agree"])
                if a and c]
        if not both:
            continue
        mine, theirs = (float(np.median([x[i] for x in both])) * 1e3 for i in (0, 1))
        out["median_solve_ms"][name] = mine
        out["median_solve_ms"][baseline] = theirs
        out["ratio_solve"][name] = mine / theirs
        # the same instance back to back: robust to load that shifts between instances
        out.setdefault("paired_ratio_median", {})[name] = float(np.median([t / u for t, u in both]))
        out["instances_compared"] = len(both)
    ratio = out["ratio_solve"].get("rust default", np.nan)
    out["acceptance"] = {"sparse_solve_median_ratio": {
        "value": ratio, "target": BASELINE_TARGET, "op": "<=",
        "passed": bool(np.isfinite(ratio) and ratio <= BASELINE_TARGET)}}
    return out


def print_baseline(name: str, info: dict, instances: int) -> None:
    per = ", ".join(f"{k} {a}/{n}" for k, (a, n) in info["agreeing_per_support"].items())
    print(f"side by side with {name} ({info['core']}): agrees with rust full on {per}; "
          f"{info.get('instances_compared', 0)} of {instances} instances compared")
    if info["parameters_not_taken"]:
        print(f"  {name} did not take: {', '.join(info['parameters_not_taken'])}")
    for f, ratio in info["ratio_solve"].items():
        print(f"  {f:<15} solve median {info['median_solve_ms'][f]:7.3f} ms vs "
              f"{info['median_solve_ms'][name]:7.3f} ms: x {ratio:.3f} (median of the "
              f"per-instance ratios x {info['paired_ratio_median'][f]:.3f})")
    check = info["acceptance"]["sparse_solve_median_ratio"]
    print(f"  acceptance (issue 9): rust default <= {BASELINE_TARGET:.3f} x {name}: "
          f"{'pass' if check['passed'] else 'FAIL'} ({check['value']:.3f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=200)
    parser.add_argument("--sequence", choices=("random", "receding"), default="random",
                        help="random: unrelated seeded instances (default); receding: the "
                        "receding-horizon sequence of a trot re-solved every 16 ms, solved in "
                        "order as the controller does (mpc_reference.receding_problem)")
    parser.add_argument("--json", type=Path, default=Path("target/bench/bench_mpc.json"))
    parser.add_argument("--baseline", type=parse_baseline, action="append", default=[],
                        metavar="NAME=PYTHONPATH",
                        help="another build's core solving the same instances side by side")
    args = parser.parse_args()

    params = MpcParams.of(_core.Mpc())
    if args.sequence == "receding":
        # 1000 warm-up steps build every pattern; the measured steps continue the sequence.
        warm = [receding_problem(s, params) for s in range(1000)]
        problems = [receding_problem(1000 + s, params) for s in range(args.instances)]
    else:
        rng = np.random.default_rng(0)
        problems = [random_problem(rng, params) for _ in range(args.instances)]
        warm = [random_problem(np.random.default_rng(1), params) for _ in range(40)]

    # "call" is the Python call (conversions + update + solve); "solve" is the update + solve
    # time the Rust core measures itself. The formulations alternate instance by instance.
    mpcs = {name: _core.Mpc({"mpc": cfg}) for name, cfg in RUST_CASES.items()}
    solver_cfg = mpcs["rust full"].config()["mpc"]
    baselines: dict[str, dict] = {}
    for name, so in args.baseline:
        b = load_baseline(name, so)
        mpcs[name], not_taken = baseline_mpc(
            b.core, params, {"tol": solver_cfg["tol"], "max_iter": solver_cfg["max_iter"]})
        baselines[name] = {"core": str(so), "parameters_not_taken": not_taken}
    supports = [support(p.contact) for p in problems]

    def timed_solve(mpc, p) -> tuple[float, dict | None]:
        t0 = time.perf_counter()
        try:
            out = mpc.solve(**p.solve_kwargs())
        except (ValueError, TypeError, RuntimeError):  # a baseline that cannot take it
            out = None
        return time.perf_counter() - t0, out

    warm_up = warm if args.sequence == "receding" else warm + problems[:40]
    for p in warm_up:  # warm-up, and every pattern's solver built
        for mpc in mpcs.values():
            timed_solve(mpc, p)
    samples: dict[str, dict[str, list]] = {
        name: {"call": [], "solve": [], "iters": [], "forces": [], "warm": []} for name in mpcs
    }
    for p in problems:
        for name, mpc in mpcs.items():
            call, out = timed_solve(mpc, p)
            s = samples[name]
            ok = out is not None and str(out["status"]) == "Solved"
            s["call"].append(call)
            s["solve"].append(out["solve_time_s"] if ok else np.nan)
            s["iters"].append(out["iterations"] if ok else np.nan)
            s["warm"].append(bool(ok and out.get("from_active_set", False)))
            s["forces"].append(np.asarray(out["forces"]) if ok else None)
    rust_forces = samples["rust full"]["forces"]
    rows: dict[str, dict] = {}
    for name, s in samples.items():
        agree = [f is not None and g is not None and float(np.max(np.abs(f - g))) <= AGREE_N
                 for f, g in zip(s["forces"], rust_forces)]
        diffs = [
            np.linalg.norm(f - g) / max(np.linalg.norm(g), 1)
            for f, g in zip(s["forces"], rust_forces) if f is not None and g is not None
        ]
        kept = [t for t, a in zip(s["solve"], agree) if a]
        rows[name] = {
            "call": percentiles(s["call"]),
            "solve": percentiles(kept) if kept else percentiles([np.nan]),
            "mean_iterations": float(np.nanmean(s["iters"])),
            "from_active_set": int(sum(s["warm"])),
            "max_force_diff_to_rust": float(max(diffs)) if diffs else None,
            "failed": sum(f is None for f in s["forces"]),
            "agreeing_per_support": {
                k: [sum(a for a, sk in zip(agree, supports) if sk == k), supports.count(k)]
                for k in sorted(set(supports))},
            "_solve": s["solve"], "_agree": agree,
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
            if f_rust is None:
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
    print(f"MPC QP, N = 10, {args.instances} {args.sequence} instances; times in ms (median / "
          "p99 / max); 'warm' = solves from the predicted active set")
    header = f"{'backend':<15} {'call (build+solve)':>24} {'solve only':>24} {'x full call':>11}"
    print(header + f" {'x full solve':>12} {'failed':>6} {'max |df|':>9} {'iter':>6} {'warm':>5}")
    for name, r in rows.items():
        call, solve = r["call"], r["solve"]
        fmt = "{median_ms:7.3f} /{p99_ms:7.3f} /{max_ms:7.3f}"
        diff = r.get("max_force_diff_to_rust")
        iters = r.get("mean_iterations")
        print(
            f"{name:<15} {fmt.format(**call):>24} {fmt.format(**solve):>24} "
            f"{call['median_ms'] / base:>11.2f} {solve['median_ms'] / base_solve:>12.2f} "
            f"{r.get('failed', 0):>6} {'' if diff is None else f'{diff:.1e}':>9} "
            f"{'' if iters is None else f'{iters:.2f}':>6} {r.get('from_active_set', ''):>5}"
        )
    for name in rows:
        rows[name]["ratio_call_to_rust"] = rows[name]["call"]["median_ms"] / base
        rows[name]["ratio_solve_to_rust"] = rows[name]["solve"]["median_ms"] / base_solve
    for name, info in baselines.items():
        info.update(side_by_side(rows, name))
        print_baseline(name, info, args.instances)
    for r in rows.values():
        if "_solve" in r:  # per instance, ms (null: failed or disagreeing)
            r["solve_ms"] = [t * 1e3 if a else None for t, a in zip(r.pop("_solve"),
                                                                     r.pop("_agree"))]
    write_json(args.json, {"benchmark": "bench_mpc", "instances": args.instances,
                           "sequence": args.sequence, "rows": rows,
                           "baselines": baselines}, non_finite="null")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
