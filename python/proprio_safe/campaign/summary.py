"""``campaign summary DIR``: success rates and metric distributions against each axis, as
text tables (rich) and a figure (matplotlib).

A run succeeds when it finished (status "ok") and the robot did not fall (a stairs run: when it
ended on the far level of the flight). Metric distributions are over the finished runs: median
and the 10-90 % range per axis value.
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from .deps import require
from .table import ResultStore

#: Metrics shown by default, per experiment (those with no value in the table are dropped).
DEFAULT_METRICS = {
    "walk": ("mean_vx", "max_pitch_roll_error_deg", "est_pos_mae_z_m", "min_margin_to_edge_m"),
    "cliff": ("approach_min_margin_m", "left_min_margin_m", "approach_final_speed_mps",
              "cbf_active_fraction"),
    "stairs": ("final_x", "scuffs", "ground_probes", "step_touchdowns"),
}


#: What a success is, per experiment (:meth:`Results.success`).
SUCCESS_TEXT = {"walk": "finished, no fall", "cliff": "finished, no fall",
                "stairs": "finished on the far level"}


@dataclass
class Results:
    """A campaign folder's table as columns (lists), with its spec's axes and experiment."""

    folder: Path
    name: str
    experiment: str
    axes: list[str]
    columns: dict[str, list[Any]]

    @property
    def n(self) -> int:
        """Number of rows."""
        return len(self.columns["run_id"])

    def success(self) -> np.ndarray:
        """Per row: finished and did not fall (a stairs run: finished on the far level)."""
        if self.experiment == "stairs":
            return np.array([s == "ok" and r is True
                             for s, r in zip(self.columns["status"], self.columns["reached"])])
        return np.array([s == "ok" and f is False
                         for s, f in zip(self.columns["status"], self.columns["fell"])])

    def varying_axes(self) -> list[str]:
        """The axes with more than one value in the table."""
        return [a for a in self.axes if len(set(self.columns[a])) > 1]

    def metric(self, name: str) -> np.ndarray:
        """A metric column as floats (NaN where null), finished runs only stay finite."""
        return np.array([math.nan if v is None else float(v) for v in self.columns[name]])


def load_results(folder: os.PathLike[str] | str) -> Results:
    """Reads a campaign folder."""
    store = ResultStore.open(folder)
    meta = store.meta()
    return Results(Path(folder), meta["name"], meta["experiment"], list(meta["axes"]),
                   store.read().to_pydict())


def _pick_metrics(res: Results, metrics: Optional[Sequence[str]]) -> list[str]:
    if metrics:
        unknown = [m for m in metrics if m not in res.columns]
        if unknown:
            raise ValueError(f"--metric: {unknown[0]!r} is not a column (expected one of "
                             f"{', '.join(sorted(res.columns))})")
        return list(metrics)
    return [m for m in DEFAULT_METRICS[res.experiment]
            if np.isfinite(res.metric(m)).any()]


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _dist(x: np.ndarray) -> str:
    x = x[np.isfinite(x)]
    if not x.size:
        return "-"
    p10, p50, p90 = np.percentile(x, [10, 50, 90])
    return f"{p50:.3g} [{p10:.3g}, {p90:.3g}]"


def _groups(res: Results, axis: str) -> list[tuple[Any, np.ndarray]]:
    col = res.columns[axis]
    return [(v, np.array([c == v for c in col])) for v in sorted(set(col))]


def summary_text(res: Results, metrics: Optional[Sequence[str]] = None,
                 width: int = 160) -> str:
    """The summary tables as text: totals, then per varying axis one line per value with runs,
    finished, fell and success rates and the metric distributions."""
    rich_console = require("rich.console", "campaign summary")
    rich_table = require("rich.table", "campaign summary")
    metrics = _pick_metrics(res, metrics)
    out = io.StringIO()
    console = rich_console.Console(file=out, width=width, color_system=None,
                                   force_terminal=False)
    status = res.columns["status"]
    ok = sum(s == "ok" for s in status)
    succ = res.success()
    out.write(
        f"campaign {res.name} ({res.experiment}) in {res.folder}: {res.n} runs, {ok} finished, "
        f"{sum(s == 'error' for s in status)} errors, {sum(s == 'timeout' for s in status)} "
        f"timeouts; success ({SUCCESS_TEXT[res.experiment]}) "
        f"{succ.mean() if res.n else 0:.1%}\n"
    )
    ok_mask = np.array([s == "ok" for s in status])
    for axis in res.varying_axes() or res.axes[:1]:
        table = rich_table.Table(title=f"by {axis}", title_justify="left")
        for name in (axis, "runs", "finished", "fell", "success"):
            table.add_column(name, justify="right")
        for m in metrics:
            table.add_column(f"{m}\nmedian [p10, p90]", justify="right")
        for value, sel in _groups(res, axis):
            fin = sel & ok_mask
            fell = np.array([f is True for f in res.columns["fell"]]) & fin
            cells = [_fmt(value), str(int(sel.sum())), str(int(fin.sum())),
                     f"{fell.sum() / max(1, fin.sum()):.0%}",
                     f"{succ[sel].mean():.0%}"]
            cells += [_dist(res.metric(m)[fin]) for m in metrics]
            table.add_row(*cells)
        console.print(table)
    errors = [e for e in res.columns["error"] if e]
    if errors:
        out.write(f"first error: {errors[0]}\n")
    return out.getvalue()


def plot_summary(res: Results, path: os.PathLike[str] | str,
                 metrics: Optional[Sequence[str]] = None) -> Path:
    """A figure: per varying axis a row with the success rate against the axis value and one
    box plot per metric; with two or more varying axes, a last row with the success rate over
    the first two (a map). Returns ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    metrics = _pick_metrics(res, metrics)
    axes_names = res.varying_axes() or res.axes[:1]
    two = len(axes_names) >= 2
    nrows = len(axes_names) + (1 if two else 0)
    ncols = 1 + len(metrics)
    fig, grid = plt.subplots(nrows, ncols, figsize=(3.2 * ncols, 2.6 * nrows), squeeze=False)
    succ = res.success()
    ok_mask = np.array([s == "ok" for s in res.columns["status"]])
    for r, axis in enumerate(axes_names):
        groups = _groups(res, axis)
        labels = [_fmt(v) for v, _ in groups]
        ax = grid[r][0]
        ax.bar(range(len(groups)), [succ[sel].mean() for _, sel in groups], color="tab:green")
        ax.set_ylim(0, 1)
        ax.set_ylabel("success rate")
        ax.set_xticks(range(len(groups)), labels, rotation=45, fontsize=7)
        ax.set_xlabel(axis)
        for c, m in enumerate(metrics, start=1):
            ax = grid[r][c]
            values = res.metric(m)
            data = [values[sel & ok_mask & np.isfinite(values)] for _, sel in groups]
            ax.boxplot([d if d.size else [math.nan] for d in data])
            ax.set_xticks(range(1, len(groups) + 1), labels, rotation=45, fontsize=7)
            ax.set_xlabel(axis)
            ax.set_title(m, fontsize=8)
    if two:
        a, b = axes_names[:2]
        va, vb = [v for v, _ in _groups(res, a)], [v for v, _ in _groups(res, b)]
        rate = np.full((len(va), len(vb)), np.nan)
        col_a, col_b = res.columns[a], res.columns[b]
        for i, x in enumerate(va):
            for j, y in enumerate(vb):
                sel = np.array([p == x and q == y for p, q in zip(col_a, col_b)])
                if sel.any():
                    rate[i, j] = succ[sel].mean()
        gs = grid[-1][0].get_gridspec()
        for a_ in grid[-1]:
            a_.remove()
        ax = fig.add_subplot(gs[-1, : min(2, ncols)])  # the map spans two panels
        im = ax.imshow(rate, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
        ax.set_yticks(range(len(va)), [_fmt(v) for v in va], fontsize=7)
        ax.set_xticks(range(len(vb)), [_fmt(v) for v in vb], rotation=45, fontsize=7)
        ax.set_ylabel(a)
        ax.set_xlabel(b)
        ax.set_title("success rate", fontsize=8)
        fig.colorbar(im, ax=ax)
    fig.suptitle(f"campaign {res.name}: {res.n} runs")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
