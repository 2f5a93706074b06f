"""Campaign throughput on this machine: the local process pool against Ray, and the per-run
cost a cluster estimate starts from.

One spec of ``--runs`` walks on flat ground (``--seconds`` simulated each, 0.4 m/s, one seed per
run) is run into a fresh folder by each case: the local pool with 1 and with ``--jobs`` workers,
and a local Ray of ``--jobs`` CPUs. Per case: the wall time of the whole campaign (pool or Ray
start included), the time to the first finished row (start-up), runs per minute over the whole
campaign and over its steady part (first to last row), the median wall time of one run inside its
worker, and the simulated seconds per wall second. A serial in-process run of the same walk
(no pool) gives the bare per-run cost.

Prints a table (rich) and writes JSON (``--json PATH``). The machine is shared: compare the cases
of one invocation with each other, not with another day's figures.

Run: ``python benches/bench_campaign.py --runs 8 --seconds 5 --jobs 2 --json campaign.json``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from proprio_safe.campaign.backends import LocalBackend, RayBackend
from proprio_safe.campaign.driver import run_campaign
from proprio_safe.campaign.runs import run_row
from proprio_safe.campaign.spec import expand, parse_spec
from proprio_safe.campaign.table import ResultStore
from proprio_safe.jsonio import write_json


def bench_spec(runs: int, seconds: float) -> Any:
    """The benchmark campaign: ``runs`` seeds of a ``seconds`` walk at 0.4 m/s on flat."""
    return parse_spec({
        "campaign": {"name": "bench", "seconds": seconds, "timeout_s": 60 * seconds + 120},
        "fixed": {"command.vx": 0.4},
        "axes": {"seed": {"range": [0, runs - 1]}},
    }, source="bench")


def run_case(name: str, backend: Any, spec: Any, folder: Path) -> dict[str, Any]:
    """Runs ``spec`` on ``backend`` into ``folder`` and measures it."""
    t0 = time.time()
    report = run_campaign(spec, folder, backend, quiet=True)
    wall = time.time() - t0
    rows = ResultStore.open(folder).read().to_pylist()
    if report.statuses != {"ok": len(rows)}:
        raise RuntimeError(f"{name}: not every run finished: {report.statuses}")
    finished = sorted(r["finished_at"] for r in rows)
    first, last = finished[0] - t0, finished[-1] - t0
    steady = (len(rows) - 1) / (last - first) * 60 if len(rows) > 1 and last > first else None
    run_wall = statistics.median(r["wall_s"] for r in rows)
    sim = sum(r["sim_time_s"] for r in rows)
    return {
        "case": name,
        "runs": len(rows),
        "wall_s": wall,
        "first_row_s": first,
        "runs_per_min": len(rows) / wall * 60,
        "steady_runs_per_min": steady,
        "median_run_wall_s": run_wall,
        "sim_s_per_wall_s": sim / wall,
    }


def serial_cost(spec: Any, repeats: int) -> dict[str, Any]:
    """Wall time of the benchmark walk run in this process (no pool), median of ``repeats``."""
    row = expand(spec)[0]
    run_row(row)  # warm-up: imports, model compilation
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run_row(row)
        times.append(time.perf_counter() - t0)
    return {"case": "serial (in process)", "runs": repeats, "median_run_wall_s":
            statistics.median(times), "sim_s_per_wall_s": result["sim_time_s"]
            / statistics.median(times)}


def main() -> None:
    """Runs the cases, prints the table and writes the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated time per run, s")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--serial", type=int, default=2, help="repeats of the serial run")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()

    spec = bench_spec(args.runs, args.seconds)
    cases = [serial_cost(spec, args.serial)]
    with tempfile.TemporaryDirectory(prefix="bench_campaign_") as tmp:
        for name, backend in (
            ("local, 1 worker", LocalBackend(1)),
            (f"local, {args.jobs} workers", LocalBackend(args.jobs)),
            (f"ray, {args.jobs} CPUs", RayBackend(jobs=args.jobs)),
        ):
            cases.append(run_case(name, backend, spec, Path(tmp) / name.replace(" ", "_")))

    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"campaign of {args.runs} walks of {args.seconds:g} s on flat "
                        f"({os.cpu_count()} cores, {platform.machine()})")
    cols = ("case", "wall_s", "first_row_s", "runs_per_min", "steady_runs_per_min",
            "median_run_wall_s", "sim_s_per_wall_s")
    for c in cols:
        table.add_column(c.replace("_", " "), justify="right")
    for case in cases:
        table.add_row(*(case[c] if c == "case" else
                        "-" if case.get(c) is None else f"{case[c]:.2f}" for c in cols))
    Console(width=150).print(table)
    if args.json:
        out = {"runs": args.runs, "seconds": args.seconds, "jobs": args.jobs,
               "cpu_count": os.cpu_count(), "machine": platform.machine(), "cases": cases}
        write_json(args.json, out)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
