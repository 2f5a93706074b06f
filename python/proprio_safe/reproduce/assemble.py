"""Combines the runs of each experiment into its results (checks and figures).

Single-run experiments (terrain, contact) are their run's output. The state experiment is
summarised over its seeds, the cliff pair and the local runs are scored by the acceptance
functions of :mod:`proprio_safe.experiments.safety`; their figures are drawn here. A failed
run turns its experiment into ``{"error": ...}`` with no checks.
"""

from __future__ import annotations

import traceback
from pathlib import Path
from typing import Any, Callable, Sequence

from .plan import LOCAL_AXES, Task, TaskResult

#: The experiments of the report, in the paper's order.
EXPERIMENTS = ("terrain", "contact", "state", "cliff", "local")


def _outputs(tasks: Sequence[Task], results: dict[str, TaskResult], experiment: str
             ) -> tuple[dict[str, Any], list[str]]:
    """The outputs of the experiment's runs by task name, and the errors of its failed runs."""
    outputs, errors = {}, []
    for t in tasks:
        if t.experiment != experiment:
            continue
        r = results.get(t.name)
        if r is None:
            errors.append(f"{t.name}: not run")
        elif r.error is not None:
            errors.append(f"{t.name}:\n{r.error}")
        else:
            outputs[t.name] = r.output
    return outputs, errors


def _state(outputs: dict[str, Any], fig_dir: Path) -> dict[str, Any]:
    from ..experiments.state_estimation import summarise_state_runs

    runs = sorted(outputs.values(), key=lambda r: r["run"]["seed"])
    return summarise_state_runs(runs, fig_dir)


def _cliff(outputs: dict[str, Any], fig_dir: Path) -> dict[str, Any]:
    from ..experiments.safety import cliff_acceptance
    from ..sim.scene import load_scene
    from ..viz.safety_plots import plot_cliff_top_view

    runs = {"with_cbf": outputs["cliff_with_cbf"], "without_cbf": outputs["cliff_without_cbf"]}
    png = plot_cliff_top_view(runs, fig_dir / "safety_cliff.png", load_scene("cliff"))
    return {**runs, "acceptance": cliff_acceptance(runs["with_cbf"], runs["without_cbf"]),
            "figures": [str(png)]}


def _local(outputs: dict[str, Any], _fig_dir: Path) -> dict[str, Any]:
    from ..experiments.safety import local_acceptance

    runs = {name.removeprefix("local_"): out for name, out in outputs.items()}
    for axis in LOCAL_AXES:  # the walk dicts are not part of the report
        for key in (f"{axis}_with_cbf", f"{axis}_without_cbf"):
            if key in runs:
                runs[key] = {k: v for k, v in runs[key].items() if k != "walk"}
    return {"runs": runs, "acceptance": local_acceptance(runs), "figures": []}


def _single(name: str) -> Callable[[dict[str, Any], Path], dict[str, Any]]:
    return lambda outputs, _fig_dir: outputs[name]


_COMBINE: dict[str, Callable[[dict[str, Any], Path], dict[str, Any]]] = {
    "terrain": _single("terrain"),
    "contact": _single("contact"),
    "state": _state,
    "cliff": _cliff,
    "local": _local,
}


def assemble(tasks: Sequence[Task], results: dict[str, TaskResult], fig_dir: Path
             ) -> dict[str, dict[str, Any]]:
    """The results of every experiment of :data:`EXPERIMENTS`, each with ``acceptance`` and
    ``figures`` (or ``error`` and no checks when one of its runs or its scoring failed)."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    out: dict[str, dict[str, Any]] = {}
    for name in EXPERIMENTS:
        outputs, errors = _outputs(tasks, results, name)
        if errors:
            out[name] = {"error": "\n".join(errors), "acceptance": {}, "figures": []}
            continue
        try:
            out[name] = _COMBINE[name](outputs, fig_dir)
        except Exception:  # noqa: BLE001 - reported; the experiment counts as failed
            out[name] = {"error": traceback.format_exc(), "acceptance": {}, "figures": []}
    return out
