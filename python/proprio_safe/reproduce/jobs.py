"""The jobs of ``reproduce``: one per experiment, and one per cliff run (with and without CBFs),
each a top-level function of plain arguments so that a process pool can run it.

Durations: the experiments' own (full) or short ones (``quick``: a smoke run of every
experiment for CI, whose numbers are not expected to meet the paper's bounds). The cliff runs
keep their full route in both modes: the map must be collected before the hazard can be seen.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: Quick durations, s, and the quick number of state seeds.
QUICK_SECONDS = {"terrain": 10.0, "contact": 5.0, "state": 6.0}
QUICK_STATE_SEEDS = 2
FULL_STATE_SEEDS = 10


@dataclass(frozen=True)
class Job:
    """One unit of work: ``kind`` (terrain, contact, state, cliff_cbf, cliff_no_cbf)."""

    kind: str
    quick: bool
    out_dir: str


def plan(out_dir: str, quick: bool) -> list[Job]:
    """Every job of the report, longest first (so a pool starts them first)."""
    kinds = ("cliff_cbf", "cliff_no_cbf", "state", "terrain", "contact")
    return [Job(k, quick, str(Path(out_dir) / "runs")) for k in kinds]


def _finite(value: Any) -> Any:
    """``value`` with non-finite floats as None (strict JSON), numpy scalars as Python ones."""
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if hasattr(value, "tolist"):
        return _finite(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_job(job: Job) -> dict[str, Any]:
    """Runs ``job``; returns its results (strict-JSON-ready) and writes them to
    ``<out_dir>/<kind>.json``; figures go to ``out_dir``."""
    out = Path(job.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if job.kind == "terrain":
        from ..experiments.terrain_estimation import run_terrain_experiment

        kw = {"seconds": QUICK_SECONDS["terrain"]} if job.quick else {}
        results = run_terrain_experiment(seed=0, out_dir=out, **kw)
    elif job.kind == "contact":
        from ..experiments.contact_estimation import run_contact_experiment

        kw = {"seconds": QUICK_SECONDS["contact"]} if job.quick else {}
        results = run_contact_experiment(seed=0, out_dir=out, **kw)
    elif job.kind == "state":
        from ..experiments.state_estimation import run_state_experiment

        kw = {"seconds": QUICK_SECONDS["state"]} if job.quick else {}
        seeds = range(QUICK_STATE_SEEDS if job.quick else FULL_STATE_SEEDS)
        results = run_state_experiment(seeds=seeds, out_dir=out, **kw)
    elif job.kind in ("cliff_cbf", "cliff_no_cbf"):
        from ..experiments.safety import run_cliff

        results = run_cliff(0, cbf=job.kind == "cliff_cbf", heading_deg=0.0)
    else:
        raise ValueError(f"job.kind: {job.kind!r} is not a reproduce job")
    results = _finite(results)
    (out / f"{job.kind}.json").write_text(
        json.dumps(results, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return results
