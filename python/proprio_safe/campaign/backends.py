"""Where runs execute: a local process pool (pebble) or Ray.

Both take the rows still to run and yield the result rows in batches (the runs that finished
together; one row per input row in all), in completion order:
the run's own row (``runs.run_row``: "ok", or "error" when it raised), a ``"timeout"`` row
when it ran past the limit (its worker is killed), or, when its worker died (killed, out of
memory, a crash in native code), a retry on a fresh worker up to ``retries`` times and then an
``"error"`` row. No row is lost and none is yielded twice.

A run function other than :func:`~proprio_safe.campaign.runs.run_row` may be given (tests); it
must be importable by name in the workers (a module-level function).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import time
from collections import deque
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Optional, Protocol, Sequence

from .deps import require
from .runs import failure_row, run_row
from .spec import RunRow

RunFn = Callable[[RunRow], dict[str, Any]]

#: One thread per run (Ray does the same for 1-CPU tasks): a run is one core's worth of work.
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


class Backend(Protocol):
    """Runs rows and yields their result rows as they finish, in batches."""

    name: str

    def run(self, rows: Sequence[RunRow], timeout_s: float,
            retries: int) -> Iterator[list[dict[str, Any]]]: ...


def _with_attempts(result: dict[str, Any], attempt: int) -> dict[str, Any]:
    result["attempts"] = attempt
    return result


@contextmanager
def _single_threaded_children() -> Iterator[None]:
    """Sets the thread-count variables that spawned workers inherit; restores them after."""
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    for k in _THREAD_VARS:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


class LocalBackend:
    """A pool of ``jobs`` spawned worker processes on this machine (pebble's ProcessPool: a
    per-task timeout that kills the worker, and dead workers replaced)."""

    name = "local"

    def __init__(self, jobs: Optional[int] = None, run_fn: RunFn = run_row) -> None:
        self.jobs = jobs or os.cpu_count() or 1
        self.run_fn = run_fn

    def run(self, rows: Sequence[RunRow], timeout_s: float,
            retries: int) -> Iterator[list[dict[str, Any]]]:
        pebble = require("pebble", "the local campaign backend")
        queue = deque((row, 1) for row in rows)
        pending: dict[Any, tuple[RunRow, int, float]] = {}
        with _single_threaded_children():
            pool = pebble.ProcessPool(max_workers=self.jobs,
                                      context=multiprocessing.get_context("spawn"))
            try:
                while queue or pending:
                    while queue and len(pending) < 2 * self.jobs:
                        row, attempt = queue.popleft()
                        future = pool.schedule(self.run_fn, args=(row,), timeout=timeout_s)
                        pending[future] = (row, attempt, time.perf_counter())
                    done, _ = concurrent.futures.wait(
                        pending, return_when=concurrent.futures.FIRST_COMPLETED)
                    batch = []
                    for future in done:
                        row, attempt, t0 = pending.pop(future)
                        try:
                            batch.append(_with_attempts(future.result(), attempt))
                        except concurrent.futures.TimeoutError:
                            batch.append(failure_row(
                                row, "timeout", f"ran longer than {timeout_s:g} s",
                                attempts=attempt, wall_s=timeout_s))
                        except pebble.ProcessExpired as e:
                            if attempt <= retries:
                                queue.append((row, attempt + 1))
                            else:
                                batch.append(failure_row(
                                    row, "error", f"worker died (exit code {e.exitcode}) "
                                    f"{attempt} times", attempts=attempt,
                                    wall_s=time.perf_counter() - t0))
                        except Exception as e:  # e.g. a row that cannot be sent to a worker
                            batch.append(failure_row(row, "error", f"{type(e).__name__}: {e}",
                                                     attempts=attempt))
                    if batch:
                        yield batch
            finally:
                pool.stop()
                pool.join()


def _call(run_fn: RunFn, row: RunRow) -> dict[str, Any]:
    return run_fn(row)


class RayBackend:
    """Ray tasks of one CPU each: ``ray.init(address=address)`` (None: a local Ray of ``jobs``
    CPUs started and shut down here; ``"auto"`` or ``"HOST:PORT"``: a running cluster). At most
    ``jobs`` tasks (default: the cluster's CPUs) are in flight, so a task's clock starts when
    it is submitted; a task past the timeout is cancelled with its worker."""

    name = "ray"

    def __init__(self, jobs: Optional[int] = None, address: Optional[str] = None,
                 run_fn: RunFn = run_row) -> None:
        self.jobs = jobs
        self.address = address
        self.run_fn = run_fn

    def run(self, rows: Sequence[RunRow], timeout_s: float,
            retries: int) -> Iterator[list[dict[str, Any]]]:
        ray = require("ray", "the Ray campaign backend")
        started = False
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "logging_level": "ERROR",
                                      "log_to_driver": False}
            if self.address is None:
                kwargs["num_cpus"] = self.jobs or os.cpu_count() or 1
            ray.init(address=self.address, **kwargs)
            started = True
        try:
            yield from self._run(ray, rows, timeout_s, retries)
        finally:
            if started:
                ray.shutdown()

    def _run(self, ray: Any, rows: Sequence[RunRow], timeout_s: float,
             retries: int) -> Iterator[list[dict[str, Any]]]:
        from ray.exceptions import RayError, RayTaskError

        task = ray.remote(num_cpus=1, max_retries=0)(_call)
        fn_ref = ray.put(self.run_fn)
        slots = self.jobs or max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = deque((row, 1) for row in rows)
        pending: dict[Any, tuple[RunRow, int, float]] = {}
        while queue or pending:
            while queue and len(pending) < slots:
                row, attempt = queue.popleft()
                pending[task.remote(fn_ref, row)] = (row, attempt, time.perf_counter())
            now = time.perf_counter()
            wait_s = max(0.0, min(t0 + timeout_s for _, _, t0 in pending.values()) - now)
            ready, rest = ray.wait(list(pending), num_returns=1, timeout=wait_s + 0.05)
            if ready and rest:  # everything else already finished joins the batch
                more, _ = ray.wait(rest, num_returns=len(rest), timeout=0)
                ready += more
            batch = []
            for ref in ready:
                row, attempt, t0 = pending.pop(ref)
                try:
                    batch.append(_with_attempts(ray.get(ref), attempt))
                except RayTaskError as e:  # the run function itself raised
                    batch.append(failure_row(row, "error", str(e).strip().splitlines()[-1],
                                             attempts=attempt, wall_s=time.perf_counter() - t0))
                except RayError as e:  # the worker or its node died
                    if attempt <= retries:
                        queue.append((row, attempt + 1))
                    else:
                        batch.append(failure_row(
                            row, "error", f"worker died ({type(e).__name__}) {attempt} times",
                            attempts=attempt, wall_s=time.perf_counter() - t0))
            now = time.perf_counter()
            for ref, (row, attempt, t0) in list(pending.items()):
                if now - t0 > timeout_s:
                    ray.cancel(ref, force=True)
                    del pending[ref]
                    batch.append(failure_row(row, "timeout", f"ran longer than {timeout_s:g} s",
                                             attempts=attempt, wall_s=now - t0))
            if batch:
                yield batch


def make_backend(name: str, *, jobs: Optional[int] = None, address: Optional[str] = None,
                 run_fn: RunFn = run_row) -> Backend:
    """The backend called ``name`` ("local" or "ray")."""
    if name == "local":
        if address is not None:
            raise ValueError("--address: only with --backend ray")
        return LocalBackend(jobs, run_fn)
    if name == "ray":
        return RayBackend(jobs, address, run_fn)
    raise ValueError(f"--backend: {name!r} (expected 'local' or 'ray')")
