"""The jobs of ``reproduce``: one per experiment, one per seed of the state experiment and one per
cliff run (with and without CBFs), each run by a top-level function of plain arguments so that a
process pool can run it.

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
    """One unit of work: ``kind`` (terrain, contact, state_seed, cliff_cbf, cliff_no_cbf) and
    the seed of a ``state_seed`` job."""

    kind: str
    quick: bool
    out_dir: str
    seed: int = 0

    @property
    def name(self) -> str:
        return f"state_seed{self.seed}" if self.kind == "state_seed" else self.kind


def plan(out_dir: str, quick: bool) -> list[Job]:
    """Every job of the report, longest first (so a pool starts them first)."""
    runs = str(Path(out_dir) / "runs")
    n_seeds = QUICK_STATE_SEEDS if quick else FULL_STATE_SEEDS
    return ([Job("cliff_cbf", quick, runs), Job("cliff_no_cbf", quick, runs)]
            + [Job("state_seed", quick, runs, seed) for seed in range(n_seeds)]
            + [Job("terrain", quick, runs), Job("contact", quick, runs)])


def finite(value: Any) -> Any:
    """``value`` with non-finite floats as None (strict JSON), numpy scalars as Python ones."""
    if isinstance(value, dict):
        return {str(k): finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite(v) for v in value]
    if hasattr(value, "tolist"):
        return finite(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_job(job: Job) -> dict[str, Any]:
    """Runs ``job``; returns its results (strict-JSON-ready; a state seed's also carry its
    height profiles) and writes them to ``<out_dir>/<name>.json``; figures go to ``out_dir``."""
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
    elif job.kind == "state_seed":
        from ..experiments.state_estimation import run_state_seed

        kw = {"seconds": QUICK_SECONDS["state"]} if job.quick else {}
        run, profile = run_state_seed(job.seed, **kw)
        # the profiles (arrays) go back to the parent for the figure; the scores to JSON
        results = {"run": finite(run), "profile": profile}
        (out / f"{job.name}.json").write_text(
            json.dumps(results["run"], indent=1, sort_keys=True, allow_nan=False) + "\n")
        return results
    elif job.kind in ("cliff_cbf", "cliff_no_cbf"):
        from ..experiments.safety import run_cliff

        results = run_cliff(0, cbf=job.kind == "cliff_cbf", heading_deg=0.0)
    else:
        raise ValueError(f"job.kind: {job.kind!r} is not a reproduce job")
    results = finite(results)
    (out / f"{job.name}.json").write_text(
        json.dumps(results, indent=1, sort_keys=True, allow_nan=False) + "\n")
    return results
