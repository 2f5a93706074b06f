"""``proprio-safe reproduce``: every experiment of the paper's Sec. V into report.md and
report.html (``register(subparsers)``)."""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import time
from pathlib import Path
from typing import Any


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of processes >= 1")
    return value


def register(subparsers: Any) -> None:
    """Adds the ``reproduce`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "reproduce", help="run every experiment of the paper's Sec. V into one report",
        description="Runs the terrain, contact and state estimation experiments and the cliff "
        "with and without CBFs (paper Sec. V), and writes report.md and report.html (figures "
        "embedded) with, per experiment, the paper's value, ours, the acceptance bound and "
        "pass/fail. Exit code 0 when every check passed, 1 otherwise.")
    p.add_argument("--out", default="out/reproduce", help="output folder (default out/reproduce)")
    p.add_argument("--jobs", type=_jobs, default=1,
                   help="jobs (each experiment, each state seed, each cliff run) in this many "
                   "parallel processes (default 1)")
    p.add_argument("--quick", action="store_true",
                   help="short walks and 2 state seeds (a smoke run: bounds are not expected "
                   "to be met)")
    p.set_defaults(func=_cmd_reproduce)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from ..experiments.state_estimation import state_results
    from ..sim.scene import load_scene
    from ..viz.safety_plots import plot_cliff_top_view
    from .jobs import QUICK_SECONDS, QUICK_STATE_SEEDS, finite, plan, run_job
    from .report import Section, html_report, markdown
    from .tables import contact_rows, safety_rows, state_rows, terrain_rows

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = plan(str(out), args.quick)
    t0 = time.perf_counter()
    results: dict[str, dict[str, Any]] = {}
    if args.jobs == 1:
        for job in jobs:
            print(f"reproduce: {job.name} ...", flush=True)
            results[job.name] = run_job(job)
    else:
        with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
            futures = {pool.submit(run_job, job): job.name for job in jobs}
            for f in concurrent.futures.as_completed(futures):
                results[futures[f]] = f.result()
                print(f"reproduce: {futures[f]} done", flush=True)
    seeds = [results.pop(j.name) for j in jobs if j.kind == "state_seed"]
    results["state"] = finite(state_results([s["run"] for s in seeds], seeds[0]["profile"],
                                             out / "runs"))
    (out / "runs" / "state.json").write_text(
        json.dumps(results["state"], indent=1, sort_keys=True, allow_nan=False) + "\n")
    wall = time.perf_counter() - t0
    cliff_png = plot_cliff_top_view(
        {"with_cbf": results["cliff_cbf"], "without_cbf": results["cliff_no_cbf"]},
        out / "runs" / "cliff_top_view.png", load_scene("cliff"))
    sections = [
        Section("Terrain estimation (Sec. V-A, paper_slopes)", terrain_rows(results["terrain"]),
                results["terrain"].get("figures", [])),
        Section("Contact estimation (Sec. V-B)", contact_rows(results["contact"]),
                results["contact"].get("figures", [])),
        Section("State estimation (Sec. V-C, slope_switches)", state_rows(results["state"]),
                results["state"].get("figures", []),
                note=f"{len(results['state']['seeds'])} seeds, coupled vs decoupled."),
        Section("Safety: the cliff with and without CBFs (Sec. V-D)",
                safety_rows(results["cliff_cbf"], results["cliff_no_cbf"]), [str(cliff_png)]),
    ]
    mode = (f"quick (walks of {QUICK_SECONDS['terrain']:g}/{QUICK_SECONDS['contact']:g}/"
            f"{QUICK_SECONDS['state']:g} s, {QUICK_STATE_SEEDS} state seeds; a smoke run)"
            if args.quick else "full")
    header = (f"Mode: {mode}; {args.jobs} process(es); wall time {wall:.0f} s. Simulation in "
              "MuJoCo (the paper used Gazebo).")
    passed = all(s.passed for s in sections)
    (out / "report.md").write_text(markdown(sections, header, out) + "\n")
    (out / "report.html").write_text(html_report(sections, header) + "\n")
    summary = {"passed": passed, "wall_time_s": wall, "quick": args.quick,
               "sections": {s.title: s.passed for s in sections}}
    (out / "report.json").write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n")
    for s in sections:
        print(f"{'PASS' if s.passed else 'FAIL'}  {s.title}")
    print(f"wrote {out / 'report.md'} and {out / 'report.html'} ({wall:.0f} s)")
    return 0 if passed else 1
