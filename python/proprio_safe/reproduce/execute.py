"""Runs the planned tasks, in this process or in ``jobs`` worker processes, with progress.

Worker processes are started with ``spawn`` (a fresh interpreter each, no forked MuJoCo or
solver state) and each task is seeded, so the results do not depend on ``jobs`` or on the
order in which the runs finish.
"""

from __future__ import annotations

import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Optional, Sequence, TextIO

from .plan import Task, TaskResult, run_task


class Progress:
    """Progress over the runs, drawn by tqdm on a terminal (count, elapsed time, ETA).

    When ``stream`` is not a terminal tqdm draws nothing (no carriage-return frames in a log)
    and each finished run is written as one plain line instead; ``quiet`` silences both.
    """

    def __init__(self, total: int, *, quiet: bool = False, stream: Optional[TextIO] = None,
                 label: str = "reproduce") -> None:
        from tqdm import tqdm

        self._stream = stream if stream is not None else sys.stderr
        self._quiet = quiet
        self._label = label
        self._total = total
        self._done = 0
        # disable=None: tqdm draws only on a TTY.
        self._bar = tqdm(total=total, desc=label, unit="run", file=self._stream,
                         disable=True if quiet else None, leave=True,
                         bar_format="{l_bar}{bar}| {n}/{total} runs [{elapsed}<{remaining}]")

    def say(self, text: str) -> None:
        """A line of information (above the bar on a terminal); nothing when quiet."""
        if self._quiet:
            return
        if self._bar.disable:
            print(f"{self._label}: {text}", file=self._stream, flush=True)
        else:
            self._bar.write(f"{self._label}: {text}", file=self._stream)

    def finished(self, result: TaskResult) -> None:
        """One run finished (successfully or not)."""
        self._done += 1
        status = "ok" if result.error is None else "FAILED"
        if self._bar.disable and not self._quiet:
            print(f"{self._label}: [{self._done}/{self._total}] {result.name} {status} "
                  f"({result.wall_s:.1f} s)", file=self._stream, flush=True)
        elif result.error is not None:
            self.say(f"{result.name} failed")
        self._bar.update(1)

    def close(self) -> None:
        self._bar.close()


def run_tasks(tasks: Sequence[Task], jobs: int, progress: Progress) -> dict[str, TaskResult]:
    """Runs ``tasks`` (in the given order of submission) and returns their results by name.

    Args:
        tasks: the runs (:func:`~proprio_safe.reproduce.plan.build_plan`).
        jobs: worker processes; 1 runs everything in this process.
        progress: told about each finished run.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs: {jobs!r} (expected an integer >= 1)")
    results: dict[str, TaskResult] = {}
    if jobs == 1:
        for task in tasks:
            results[task.name] = run_task(task)
            progress.finished(results[task.name])
        return results
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=context) as pool:
        futures: dict[Any, Task] = {pool.submit(run_task, t): t for t in tasks}
        for future in as_completed(futures):
            task = futures[future]
            try:
                result = future.result()
            except Exception as e:  # noqa: BLE001 - a worker died (e.g. killed): run failed
                result = TaskResult(task.name, None, f"worker process failed: {e!r}", 0.0)
            results[task.name] = result
            progress.finished(result)
    return results
