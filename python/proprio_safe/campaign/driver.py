"""Running a campaign into a folder: expand the spec, skip the runs already in the table,
run the rest on a backend and write each batch of rows the moment it arrives, with a progress
bar."""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, TextIO

from .backends import Backend
from .spec import CampaignSpec, expand
from .table import ResultStore


@dataclass
class CampaignReport:
    """What one invocation did: rows in the spec, rows skipped (already in the table), rows
    run now per status, and the wall time, s."""

    folder: Path
    total: int
    skipped: int
    statuses: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0

    @property
    def ran(self) -> int:
        """Runs executed by this invocation."""
        return sum(self.statuses.values())


def run_campaign(spec: CampaignSpec, folder: os.PathLike[str] | str, backend: Backend, *,
                 retries: int = 1, retry_failed: bool = False, quiet: bool = False,
                 stream: Optional[TextIO] = None) -> CampaignReport:
    """Runs the rows of ``spec`` that ``folder`` does not hold yet (with ``retry_failed``, also
    those whose row is an error or a timeout) on ``backend``; returns a report.

    Args:
        spec: the parsed spec.
        folder: the campaign folder (created; or the one of an earlier run of the same spec).
        backend: where runs execute.
        retries: new attempts of a run whose worker died, before it becomes an error row.
        retry_failed: also re-run rows that finished with status "error" or "timeout".
        quiet: no progress bar (there is none anyway when ``stream`` is not a terminal).
        stream: where the bar is drawn (default stderr).
    """
    from tqdm import tqdm

    rows = expand(spec)
    store = ResultStore.create(folder, spec)
    store.compact()  # merge what an interrupted campaign left
    done = store.finished()
    todo = [r for r in rows
            if r.run_id not in done or (retry_failed and done[r.run_id] != "ok")]
    report = CampaignReport(Path(folder), len(rows), len(rows) - len(todo))
    t0 = time.perf_counter()
    bar = tqdm(total=len(rows), initial=report.skipped, unit="run",
               desc=f"{spec.name} ({backend.name})", file=stream or sys.stderr,
               disable=True if quiet else None, dynamic_ncols=True)
    try:
        for batch in backend.run(todo, spec.timeout_s, retries):
            store.append(batch)  # on disk before anything else: a kill now loses nothing
            for result in batch:
                status = str(result["status"])
                report.statuses[status] = report.statuses.get(status, 0) + 1
            bar.update(len(batch))
            failed = sum(n for s, n in report.statuses.items() if s != "ok")
            if failed:
                bar.set_postfix(failed=failed, refresh=False)
    finally:
        bar.close()
        report.wall_s = time.perf_counter() - t0
    store.compact()
    return report


def describe(report: CampaignReport) -> str:
    """One line about a finished invocation."""
    parts = ", ".join(f"{n} {s}" for s, n in sorted(report.statuses.items())) or "nothing run"
    return (f"{report.total} runs in the spec: {report.skipped} already in {report.folder}, "
            f"{report.ran} run now ({parts}) in {report.wall_s:.1f} s; table "
            f"{report.folder / 'results.parquet'}")


