"""The runs of a reproduction: which experiment functions, with which seeds and durations.

A :class:`Task` is one independent simulation (a recorded walk and its replays, or one
closed-loop run) that a worker process can execute on its own; :func:`build_plan` lists them
for the full reproduction or the ``--quick`` one. Durations left at ``None`` are the
experiment's own defaults, so the full run is exactly what ``experiment ...`` and
``demo --safety`` run.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

#: Seed of the single-walk experiments (terrain, contact, cliff, local), as their commands use.
SEED = 0
#: Approach heading of the cliff pair, deg from the front edge's normal (as ``demo --safety``).
CLIFF_HEADING_DEG = 0.0
LOCAL_AXES = ("pitch", "roll")


@dataclass(frozen=True)
class Settings:
    """Seeds and simulated durations of a reproduction (s; ``None``: the experiment's default).

    The cliff runs keep their full route in both modes: the collection route is what builds
    the map the global CBF needs, so it cannot be shortened.
    """

    quick: bool = False
    state_seeds: int = 10
    terrain_s: Optional[float] = None
    contact_s: Optional[float] = None
    state_s: Optional[float] = None
    local_s: Optional[float] = None

    def describe(self) -> str:
        """One line: the mode and its shortened durations."""
        if not self.quick:
            return (f"full: the experiments' own durations, {self.state_seeds} state-estimation "
                    "seeds")
        return (f"quick: terrain {self.terrain_s:g} s, contact {self.contact_s:g} s, state "
                f"{self.state_seeds} seeds x {self.state_s:g} s, local CBF {self.local_s:g} s "
                "per run; the cliff runs in full")


FULL = Settings()
#: Short walks and 2 seeds (a CI smoke run). The terrain walk must still cross the whole
#: course (both slopes end near x = 8.7 m, about 22 s at 0.4 m/s) and the local runs must
#: outlast their 3 s hold and settle.
QUICK = Settings(quick=True, state_seeds=2, terrain_s=22.0, contact_s=6.0, state_s=10.0,
                 local_s=5.0)


@dataclass(frozen=True)
class Task:
    """One independent run: ``func`` (a key of :data:`TASKS`) called with ``kwargs``.

    ``experiment`` groups the runs whose outputs :mod:`.assemble` combines; ``cost_s`` (the
    simulated seconds, a proxy of the run time) orders the runs longest first.
    """

    name: str
    experiment: str
    func: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    cost_s: float = 0.0


@dataclass(frozen=True)
class TaskResult:
    """What a worker returns: the run's output or the error's traceback, and its wall time."""

    name: str
    output: Any
    error: Optional[str]
    wall_s: float


def _seconds(value: Optional[float]) -> dict[str, Any]:
    """The ``seconds`` keyword when given (each experiment keeps its own default otherwise)."""
    return {} if value is None else {"seconds": value}


def _terrain(seconds: Optional[float], fig_dir: str) -> dict[str, Any]:
    from ..experiments.terrain_estimation import run_terrain_experiment

    return run_terrain_experiment(seed=SEED, out_dir=fig_dir, **_seconds(seconds))


def _contact(seconds: Optional[float], fig_dir: str) -> dict[str, Any]:
    from ..experiments.contact_estimation import run_contact_experiment

    return run_contact_experiment(seed=SEED, out_dir=fig_dir, **_seconds(seconds))


def _state_seed(seed: int, seconds: Optional[float]) -> dict[str, Any]:
    from ..experiments.state_estimation import run_state_seed

    return run_state_seed(seed, **_seconds(seconds))


def _cliff(cbf: bool) -> dict[str, Any]:
    from ..experiments.safety import run_cliff

    return run_cliff(SEED, cbf, CLIFF_HEADING_DEG)


def _local(axis: str, cbf: bool, seconds: Optional[float]) -> dict[str, Any]:
    from ..experiments.safety import run_local_safety

    return run_local_safety(SEED, cbf, axis=axis, **_seconds(seconds))


#: The run functions by name (a name crosses the process boundary, a function need not).
TASKS: dict[str, Callable[..., Any]] = {
    "terrain": _terrain,
    "contact": _contact,
    "state_seed": _state_seed,
    "cliff": _cliff,
    "local": _local,
}


def run_task(task: Task) -> TaskResult:
    """Runs ``task`` (in whichever process calls it); an exception becomes the result's
    ``error`` (its traceback) so one failed run does not take the others down."""
    start = time.perf_counter()
    try:
        output, error = TASKS[task.func](**task.kwargs), None
    except Exception:  # noqa: BLE001 - reported in the report, the run counts as failed
        output, error = None, traceback.format_exc()
    return TaskResult(task.name, output, error, time.perf_counter() - start)


def build_plan(settings: Settings, fig_dir: str) -> list[Task]:
    """The runs of a reproduction, longest first; figures of single-run experiments go to
    ``fig_dir``."""
    from ..experiments import contact_estimation, state_estimation, terrain_estimation
    from ..experiments.safety import LOCAL_SECONDS, cliff_route

    if settings.state_seeds < 2:
        raise ValueError(f"state_seeds: {settings.state_seeds} (expected at least 2)")
    cliff_s = cliff_route()[1].end_s
    state_s = settings.state_s or state_estimation.SECONDS
    local_s = settings.local_s or LOCAL_SECONDS
    tasks = [
        Task("terrain", "terrain", "terrain",
             {"seconds": settings.terrain_s, "fig_dir": fig_dir},
             settings.terrain_s or terrain_estimation.SECONDS),
        Task("contact", "contact", "contact",
             {"seconds": settings.contact_s, "fig_dir": fig_dir},
             settings.contact_s or contact_estimation.SECONDS),
        *[Task(f"state_seed_{seed}", "state", "state_seed",
               {"seed": seed, "seconds": settings.state_s}, state_s)
          for seed in range(settings.state_seeds)],
        *[Task(f"cliff_{'with' if cbf else 'without'}_cbf", "cliff", "cliff", {"cbf": cbf},
               cliff_s) for cbf in (True, False)],
        *[Task(f"local_{axis}_{'with' if cbf else 'without'}_cbf", "local", "local",
               {"axis": axis, "cbf": cbf, "seconds": settings.local_s}, local_s)
          for axis in LOCAL_AXES for cbf in (True, False)],
    ]
    return sorted(tasks, key=lambda t: -t.cost_s)

