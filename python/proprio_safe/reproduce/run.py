"""One reproduction end to end: plan, run, combine, tabulate, write the report."""

from __future__ import annotations

import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from .assemble import EXPERIMENTS, assemble
from .execute import Progress, run_tasks
from .plan import Settings, build_plan
from .render import ReportInfo, all_passed, write_report
from .tables import Table, experiment_table

#: Sub-folder of the output folder that holds the figures.
FIGURES = "figures"


@dataclass(frozen=True)
class Reproduction:
    """The outcome: the tables, whether all passed, the written files and the wall time (s)."""

    tables: list[Table]
    passed: bool
    files: dict[str, Path]
    wall_s: float


def reproduce(out_dir: str | Path, settings: Settings, *, jobs: int = 1,
              quiet: bool = False) -> Reproduction:
    """Runs every experiment of the paper's Sec. V and writes the report into ``out_dir``.

    Args:
        out_dir: output folder ``<out>``: ``<out>/report.md``, ``<out>/report.html``,
            ``<out>/report.json`` and ``<out>/figures/``.
        settings: seeds and durations (:data:`~.plan.FULL` or :data:`~.plan.QUICK`).
        jobs: worker processes for the independent runs (1: all in this process).
        quiet: no progress output.
    """
    from .. import __version__

    out = Path(out_dir)
    fig_dir = out / FIGURES
    fig_dir.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    tasks = build_plan(settings, str(fig_dir))
    progress = Progress(len(tasks), quiet=quiet)
    progress.say(f"{len(tasks)} runs on {jobs} process(es); {settings.describe()}")
    try:
        results = run_tasks(tasks, jobs, progress)
    finally:
        progress.close()
    experiments: dict[str, Any] = assemble(tasks, results, fig_dir)
    tables = [experiment_table(name, experiments[name]) for name in EXPERIMENTS]
    wall = time.perf_counter() - start
    info = ReportInfo(
        mode=settings.describe(), jobs=jobs, wall_s=wall, version=__version__,
        date=datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        run_wall_s={name: r.wall_s for name, r in results.items()},
    )
    files = write_report(tables, info, experiments, out)
    return Reproduction(tables, all_passed(tables), files, wall)
