"""Top view of the cliff safety experiment (paper Sec. V-D, its CBF figure).

:func:`plot_cliff_top_view` draws the ``cliff`` blocks of
:func:`~proprio_safe.experiments.safety.run_cliff` results over the scene's height map.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from ..sim.scene import Scene  # noqa: E402

#: Grid step of the background height map, m.
MAP_STEP_M = 0.02
#: Margin around the drawn paths, m.
MARGIN_M = 0.6

#: Colour and label of each run, by its key in the results mapping.
RUN_STYLE = {
    "with_cbf": ("tab:green", "base path with CBFs"),
    "without_cbf": ("tab:red", "base path without CBFs"),
}


def _check_cliff(name: str, result: Mapping[str, Any]) -> Mapping[str, Any]:
    cliff = result.get("cliff") if isinstance(result, Mapping) else None
    if not isinstance(cliff, Mapping) or "trajectory" not in cliff or "phases" not in cliff:
        raise ValueError(f"results.{name}: expected a run_cliff result with a 'cliff' block")
    return cliff


def cliff_top_view_figure(
    results: Mapping[str, Mapping[str, Any]],
    scene: Scene,
    *,
    size_px: tuple[int, int] = (1300, 1000),
    dpi: int = 100,
) -> Any:
    """The figure of :func:`plot_cliff_top_view` (a matplotlib ``Figure``; close it after use)."""
    if not results:
        raise ValueError("results: expected at least one run_cliff result")
    cliffs = {name: _check_cliff(name, r) for name, r in results.items()}
    paths = {name: np.asarray(c["trajectory"], float).reshape(-1, 3) for name, c in cliffs.items()}
    xy_all = np.concatenate([p[:, 1:] for p in paths.values()])
    x0, y0 = xy_all.min(axis=0) - MARGIN_M
    x1, y1 = xy_all.max(axis=0) + MARGIN_M

    w_px, h_px = size_px
    # Constrained layout places each colour bar with room for its ticks and label (the two bars
    # overlapped their labels with fixed fractions and pads).
    fig, ax = plt.subplots(figsize=(w_px / dpi, h_px / dpi), dpi=dpi, layout="constrained")
    xs = np.arange(x0, x1 + MAP_STEP_M, MAP_STEP_M)
    ys = np.arange(y0, y1 + MAP_STEP_M, MAP_STEP_M)
    gx, gy = np.meshgrid(xs, ys)
    hmap = np.asarray(scene.height_at(gx, gy), float)
    img = ax.imshow(np.ma.masked_invalid(hmap), origin="lower", extent=(x0, x1, y0, y1),
                    cmap="Greys", vmin=float(np.nanmin(hmap)) - 0.5, alpha=0.6,
                    interpolation="nearest", aspect="equal")
    bar = fig.colorbar(img, ax=ax, label="terrain height (m)", shrink=0.8)
    bar.ax.set_ylim(float(np.nanmin(hmap)), float(np.nanmax(hmap)))
    for i, ((ex0, ey0), (ex1, ey1)) in enumerate(scene.cliff_edges):
        ax.plot([ex0, ex1], [ey0, ey1], color="crimson", lw=3.5, solid_capstyle="butt",
                label="declared cliff edges" if i == 0 else None)

    first = next(iter(cliffs))
    t_app = float(cliffs[first]["phases"]["approach_s"])
    p = paths[first]
    col = p[p[:, 0] < t_app]
    ax.plot(col[:, 1], col[:, 2], color="tab:blue", lw=1.6, label="collection route (truth)")
    if len(col) > 1:
        k = np.linspace(0, len(col) - 2, 12).astype(int)
        ax.quiver(col[k, 1], col[k, 2], col[k + 1, 1] - col[k, 1], col[k + 1, 2] - col[k, 2],
                  color="tab:blue", angles="xy", scale_units="xy", scale=0.25, width=0.004)
    ax.plot(col[0, 1], col[0, 2], "o", color="tab:blue", ms=8, label="spawn")

    # Runs without CBFs first, so that the (usually shorter) safe path is drawn on top.
    order = sorted(cliffs, key=lambda n: bool(cliffs[n].get("cbf", False)))
    spare = iter(["tab:purple", "tab:orange", "tab:brown", "tab:olive"])
    last_scatter: Optional[Any] = None
    for name in order:
        c = cliffs[name]
        colour, label = RUN_STYLE.get(name, (next(spare, "black"), name))
        q = paths[name]
        run = q[q[:, 0] >= float(c["phases"]["approach_s"])]
        if len(run):
            ax.plot(run[:, 1], run[:, 2], color=colour, lw=2.2,
                    ls="-" if c.get("cbf", True) else "--", label=label)
            end = run[-1]
            fell = bool(results[name].get("fell"))
            ax.plot(end[1], end[2], "X" if fell else "s", color=colour, ms=11,
                    label=f"{name}: fall" if fell else f"{name}: end")
        hz = np.asarray(c.get("hazards", []), float).reshape(-1, 7)
        if len(hz):
            ax.scatter(hz[:, 1], hz[:, 2], c=hz[:, 0], cmap="viridis", marker="x", s=28,
                       label=f"{name}: hazard S (estimate)")
            last_scatter = ax.scatter(hz[:, 4], hz[:, 5], c=hz[:, 0], cmap="viridis",
                                      marker="o", s=16, edgecolors="black", linewidths=0.4,
                                      label=f"{name}: projected S' (estimate)")
    if last_scatter is not None:
        fig.colorbar(last_scatter, ax=ax, label="time of the hazard sample (s)", shrink=0.8)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Cliff safety experiment (top view, world frame): collection route, then the\n"
                 "commanded approach to the front edge and the turn left towards the left edge")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), fontsize=8, ncols=3,
              framealpha=0.9)
    return fig


def plot_cliff_top_view(
    results: Mapping[str, Mapping[str, Any]],
    out_png: Union[str, os.PathLike[str]],
    scene: Scene,
    *,
    size_px: tuple[int, int] = (1300, 1000),
    dpi: int = 100,
) -> Path:
    """Draws the cliff runs from above (world frame, m).

    Shows the terrain height, the declared cliff edges, the collection route (the first run's
    base path before its approach), each run's base path after it (truth; keys ``with_cbf``
    and ``without_cbf`` get fixed colours, others the next free ones), falls, and the hazard
    points S and S' the controller reported (estimator frame; colour = time).

    Args:
        results: run name -> :func:`run_cliff` result.
        out_png: output PNG; parent directories are created.
        scene: the cliff scene.
        size_px: image size (width, height), pixels.
        dpi: resolution, pixels per inch.

    Returns:
        The path of the written PNG.
    """
    fig = cliff_top_view_figure(results, scene, size_px=size_px, dpi=dpi)
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_map_states(
    map_arrays: Mapping[str, Any],
    out_path: Union[str, Path],
    *,
    trajectory: Optional[np.ndarray] = None,
    title: str = "terrain map",
) -> Path:
    """Top view of an estimated map's cell states: known cells shaded by height, unknown cells
    blank, and drop cells (missing ground found by a foot, ``map_arrays["drop"]``) in red.

    Args:
        map_arrays: :meth:`Controller.map_arrays` (``heights``, ``known``, ``drop``, ``x0``,
            ``y0``, ``resolution``).
        out_path: the PNG to write (parent folders are created).
        trajectory: optional base path [[x, y], ...] (world, m).
        title: the plot title.

    Returns:
        The written path.
    """
    for key in ("heights", "known", "drop", "x0", "y0", "resolution"):
        if key not in map_arrays:
            raise ValueError(f"map_arrays.{key}: missing (expected Controller.map_arrays())")
    heights = np.asarray(map_arrays["heights"], float)
    known = np.asarray(map_arrays["known"], bool)
    drop = np.asarray(map_arrays["drop"], bool)
    res = float(map_arrays["resolution"])
    x0, y0 = float(map_arrays["x0"]), float(map_arrays["y0"])
    ny, nx = heights.shape
    extent = (x0, x0 + nx * res, y0, y0 + ny * res)
    fig, ax = plt.subplots(figsize=(6.5, 6.0), dpi=100)
    shown = np.where(known, heights, np.nan)
    im = ax.imshow(shown, origin="lower", extent=extent, cmap="viridis", interpolation="nearest")
    fig.colorbar(im, ax=ax, label="known height, m")
    overlay = np.zeros((ny, nx, 4))
    overlay[drop] = (0.9, 0.1, 0.1, 0.9)
    ax.imshow(overlay, origin="lower", extent=extent, interpolation="nearest")
    if trajectory is not None and len(trajectory):
        tr = np.asarray(trajectory, float)
        ax.plot(tr[:, 0], tr[:, 1], "k-", lw=1.2, label="base path")
    ax.plot([], [], "s", color=(0.9, 0.1, 0.1), label=f"drop cells ({int(drop.sum())})")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_title(title)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
