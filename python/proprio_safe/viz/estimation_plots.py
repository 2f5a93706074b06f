"""Figures of the estimation experiments (paper Sec. V-A/B/C), matplotlib with the Agg backend.

- :func:`plot_terrain_maps`: top views of the maps of each method and resolution beside the true
  terrain (the paper's terrain comparison figure);
- :func:`plot_terrain_planes`: support plane slope, angle error and height along the course;
- :func:`plot_state_heights`: estimated trunk height with and without terrain information vs truth;
- :func:`plot_contact`: contact decisions with and without terrain information, the force
  reading and the pseudo-contact windows (the paper's contact figure).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence, Union

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from ..sim.scene import Scene  # noqa: E402

if TYPE_CHECKING:  # pragma: no cover
    from ..experiments.map_scoring import TerrainSegment
    from ..experiments.recording import Recording, Replay

PathLike = Union[str, os.PathLike[str]]
#: Lateral half-extent of the map strips, m.
STRIP_HALF_WIDTH_M = 0.3
LEG_NAMES = ("FR", "FL", "RR", "RL")


def _save(fig: Any, out_png: PathLike, dpi: int) -> Path:
    path = Path(out_png)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def map_image(
    centres: np.ndarray, heights: np.ndarray, res: float,
    extent: tuple[float, float, float, float],
) -> np.ndarray:
    """A (ny, nx) image of map cells (centres (N, 2) m, heights (N,) m) of side ``res`` over
    ``extent`` (x0, x1, y0, y1) in m, NaN where no cell is known."""
    x0, x1, y0, y1 = extent
    nx = max(1, int(round((x1 - x0) / res)))
    ny = max(1, int(round((y1 - y0) / res)))
    img = np.full((ny, nx), np.nan)
    ix = np.floor((centres[:, 0] - x0) / res).astype(int)
    iy = np.floor((centres[:, 1] - y0) / res).astype(int)
    ok = (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
    img[iy[ok], ix[ok]] = heights[ok]
    return img


def plot_terrain_maps(
    scene: Scene,
    true_path: np.ndarray,
    replays: Mapping[tuple[str, float], Replay],
    out_png: PathLike,
    *,
    dpi: int = 100,
) -> Path:
    """Top views of every (method, resolution) map beside the true terrain.

    Args:
        scene: the scene walked on (the true terrain panel).
        true_path: true trunk positions, world, m, (T, 3).
        replays: the replays keyed by (map method, resolution in m).
        out_png: the PNG to write.
    """
    from ..experiments.map_scoring import archive_cells

    methods = sorted({m for m, _ in replays}, key=lambda m: (m != "fusion", m))
    resolutions = sorted({r for _, r in replays}, reverse=True)
    x0 = float(true_path[:, 0].min()) - 0.5
    x1 = float(true_path[:, 0].max()) + 0.5
    yc = float(np.mean(true_path[:, 1]))
    extent_base = (x0, x1, yc - STRIP_HALF_WIDTH_M, yc + STRIP_HALF_WIDTH_M)
    xs = np.arange(x0, x1, 0.01)
    ys = np.arange(extent_base[2], extent_base[3], 0.01)
    gx, gy = np.meshgrid(xs + 0.005, ys + 0.005)
    truth = np.asarray(scene.height_at(gx, gy), dtype=float)
    vmin, vmax = float(np.nanmin(truth)), float(np.nanmax(truth))
    panels = [(m, r) for m in methods for r in resolutions]
    fig, axes = plt.subplots(1 + len(panels), 1, figsize=(16.0, 1.45 * (1 + len(panels)) + 0.8))
    cmap = plt.get_cmap("terrain").copy()
    cmap.set_bad("0.85")
    img = axes[0].imshow(truth, origin="lower", extent=extent_base, cmap=cmap, vmin=vmin,
                         vmax=vmax, interpolation="nearest", aspect="equal")
    axes[0].plot(true_path[:, 0], true_path[:, 1], color="k", lw=0.6)
    axes[0].set_title("true terrain and trunk path (world frame)", fontsize=9)
    for ax, (method, res) in zip(axes[1:], panels):
        rep = replays[(method, res)]
        centres, heights, cell = archive_cells(rep.maps)
        known = 0
        if centres.size:
            im = map_image(centres, heights, cell, extent_base)
            known = int(np.isfinite(im).sum())
            ax.imshow(im, origin="lower", extent=extent_base, cmap=cmap, vmin=vmin, vmax=vmax,
                      interpolation="nearest", aspect="equal")
        ax.plot(rep.position[:, 0], rep.position[:, 1], color="k", lw=0.5, ls="--")
        ax.set_title(f"{method}, {res:g} m cells ({known} known; grey: unknown; dashed: "
                     "estimated path)", fontsize=9)
    for ax in axes:
        ax.set_xlim(extent_base[0], extent_base[1])
        ax.set_ylim(extent_base[2], extent_base[3])
        ax.tick_params(labelsize=7)
        ax.set_ylabel("y (m)", fontsize=8)
    axes[-1].set_xlabel("x (m)")
    fig.subplots_adjust(left=0.05, right=0.92, top=0.94, bottom=0.05, hspace=0.45)
    cax = fig.add_axes((0.935, 0.1, 0.01, 0.8))
    fig.colorbar(img, cax=cax, label="height (m)")
    fig.suptitle(f"Terrain maps on {scene.name}: methods x resolutions (estimator frame)",
                 fontsize=11)
    return _save(fig, out_png, dpi)


def _signed_slope_deg(normal: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Slope of a plane along the heading, deg (positive uphill)."""
    along = normal[:, 0] * np.cos(yaw) + normal[:, 1] * np.sin(yaw)
    return np.degrees(np.arctan2(-along, normal[:, 2]))


def plot_terrain_planes(
    rec: Recording,
    replays: Mapping[tuple[str, float], Replay],
    baseline: Replay,
    parts: Mapping[str, Optional[TerrainSegment]],
    out_png: PathLike,
    *,
    resolution: float = 0.05,
    baseline_name: str = "local-slope",
    dpi: int = 100,
) -> Path:
    """Support plane along the course: slope angle, angle error and height under the trunk.

    Args:
        rec: the recorded walk (truth).
        replays: the replays keyed by (map method, resolution in m); ``resolution`` is drawn.
        baseline: the local-slope replay.
        parts: the scored stretches (``slope1``, ``platform``, ``slope2``), shaded.
    """
    from ..experiments.map_scoring import angle_between_deg, yaw_of

    yaw = yaw_of(rec.base_quat)
    x = rec.base_pos[:, 0]
    true_n = np.asarray(rec.scene.normal_at(x, rec.base_pos[:, 1])).reshape(-1, 3)
    true_h = np.asarray(rec.scene.height_at(x, rec.base_pos[:, 1]), dtype=float)
    variants = [(f"{m} ({r:g} m)", rep) for (m, r), rep in replays.items() if r == resolution]
    variants.append((baseline_name, baseline))
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]
    fig, axes = plt.subplots(3, 1, figsize=(12, 10), sharex=True)
    axes[0].plot(x, _signed_slope_deg(true_n, yaw), color="k", lw=2.0, label="truth")
    axes[2].plot(x, true_h, color="k", lw=2.0, label="true terrain under the trunk")
    for (name, rep), c in zip(variants, colors):
        axes[0].plot(x, _signed_slope_deg(rep.plane_normal, yaw), color=c, lw=1.0, label=name)
        axes[1].plot(x, angle_between_deg(rep.plane_normal, true_n), color=c, lw=0.8, label=name)
        k = slice(None)
        h = rep.plane_height_at(k, rep.position[:, :2])
        axes[2].plot(x, h, color=c, lw=1.0, label=f"{name}: plane height under the estimate")
        axes[2].plot(x, h - (rep.position[:, 2] - rec.base_pos[:, 2]), color=c, lw=0.8, ls=":",
                     label=f"{name}: drift-aligned")
    for ax in axes:
        for s in parts.values():
            if s is not None:
                ax.axvspan(x[s.start], x[s.stop - 1], color="0.9", zorder=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncols=2)
    axes[0].set_ylabel("deg")
    axes[0].set_title("Support plane slope along the heading (deg, uphill positive)")
    axes[1].set_ylabel("deg")
    axes[1].set_ylim(0.0, 3.0)
    axes[1].set_title("Angle between the estimated and true normals (deg; shaded: scored "
                      "stretches, edges excluded)")
    axes[2].set_ylabel("m")
    axes[2].set_title("Support plane height at the trunk's xy (m)")
    axes[2].set_xlabel("true trunk x (m)")
    fig.tight_layout()
    return _save(fig, out_png, dpi)


def plot_state_heights(
    t: np.ndarray,
    true_z: np.ndarray,
    estimates: Mapping[str, np.ndarray],
    terrain_z: np.ndarray,
    out_png: PathLike,
    *,
    mae_table: Optional[Mapping[str, Sequence[float]]] = None,
    run_labels: Optional[Sequence[str]] = None,
    title: str = "",
    dpi: int = 100,
) -> Path:
    """Estimated trunk (CoM) height with and without terrain information vs truth.

    Args:
        t: time, s, (T,).
        true_z: true trunk height, m, (T,).
        estimates: estimated trunk height per variant name, m, (T,) each.
        terrain_z: true terrain height under the trunk, m, (T,).
        mae_table: per-run MAE (m) of each variant across the runs, drawn as a bar panel.
        run_labels: the runs' names on that panel (default 0, 1, ...).
    """
    n_panels = 3 if mae_table else 2
    fig, axes = plt.subplots(n_panels, 1, figsize=(12, 3.4 * n_panels))
    ax = axes[0]
    ax.fill_between(t, terrain_z, float(np.nanmin(terrain_z)) - 0.05, color="tan", alpha=0.5,
                    label="terrain under the trunk")
    ax.plot(t, true_z, color="k", lw=2.0, label="truth")
    colors = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    for (name, z), c in zip(estimates.items(), colors):
        ax.plot(t, z, color=c, lw=1.0, label=name)
    ax.set_ylabel("z (m)")
    ax.set_title("Trunk height: estimates vs truth (m)")
    ax.legend(fontsize=8)
    ax = axes[1]
    for (name, z), c in zip(estimates.items(), colors):
        ax.plot(t, 100.0 * (z - true_z), color=c, lw=1.0, label=name)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_ylabel("cm")
    ax.set_xlabel("t (s)")
    ax.set_title("Estimated minus true trunk height (cm)")
    ax.legend(fontsize=8)
    if mae_table:
        ax = axes[2]
        names = list(mae_table)
        n_runs = len(next(iter(mae_table.values())))
        width = 0.8 / len(names)
        for i, (name, c) in enumerate(zip(names, colors)):
            ax.bar(np.arange(n_runs) + i * width, 100.0 * np.asarray(mae_table[name]), width,
                   color=c, label=name)
        ax.set_xticks(np.arange(n_runs) + 0.4 - width / 2)
        labels = list(run_labels) if run_labels is not None else [str(k) for k in range(n_runs)]
        ax.set_xticklabels(labels)
        ax.set_xlabel("run (seed)")
        ax.set_ylabel("cm")
        ax.set_title("MAE of the trunk height per run (cm)")
        ax.legend(fontsize=8)
    for a in axes:
        a.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return _save(fig, out_png, dpi)


def _shade(ax: Any, t: np.ndarray, mask: np.ndarray, color: str, label: str) -> None:
    """Shades the time spans where ``mask`` is true."""
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    dt = float(t[1] - t[0]) if t.size > 1 else 0.0
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[b - 1] + dt, color=color, alpha=0.35, lw=0,
                   label=label if k == 0 else None)


def plot_contact(
    t: np.ndarray,
    force: np.ndarray,
    true_contact: np.ndarray,
    pseudo: np.ndarray,
    decisions: Mapping[str, np.ndarray],
    out_png: PathLike,
    *,
    leg: int = 0,
    f_mid: float = 5.0,
    window_s: Optional[tuple[float, float]] = None,
    dpi: int = 100,
) -> Path:
    """Contact decisions of one leg with and without terrain information (paper contact figure).

    Args:
        t: time, s, (T,).
        force: the foot-force readings, sensor units, (T, 4).
        true_contact: true contact, (T, 4) bool.
        pseudo: pseudo-contact windows (reading suppressed while in contact), (T, 4) bool.
        decisions: contact decisions per variant name, (T, 4) bool each.
        leg: the leg drawn (0..3, FR FL RR RL).
        f_mid: the force sigmoid midpoint drawn as the threshold, sensor units.
        window_s: the time range drawn, s (default: 2 s around the first pseudo-contact).
    """
    if window_s is None:
        on = np.flatnonzero(pseudo[:, leg])
        t_mid = float(t[on[0]]) + 0.8 if on.size else float(t[len(t) // 2])
        window_s = (t_mid - 1.0, t_mid + 1.0)
    sel = (t >= window_s[0]) & (t <= window_s[1])
    ts = t[sel]
    names = list(decisions)
    fig, axes = plt.subplots(1 + len(names), 1, figsize=(12, 2.4 * (1 + len(names))),
                             sharex=True)
    ax = axes[0]
    ax.plot(ts, force[sel, leg], color="k", lw=1.0, label="foot-force reading")
    ax.axhline(f_mid, color="tab:red", ls="--", lw=1.0, label=f"F_mid = {f_mid:g}")
    _shade(ax, ts, pseudo[sel, leg] & true_contact[sel, leg], "tab:cyan", "pseudo-contact")
    ax.set_ylabel("units")
    ax.set_title(f"{LEG_NAMES[leg]} foot: force reading (pseudo-contact shaded)")
    ax.legend(fontsize=8, loc="upper right")
    colors = ["tab:blue", "tab:orange", "tab:green"]
    for i, (name, c) in enumerate(zip(names, colors)):
        ax = axes[1 + i]
        _shade(ax, ts, pseudo[sel, leg] & true_contact[sel, leg], "tab:cyan", "pseudo-contact")
        ax.step(ts, true_contact[sel, leg].astype(float) * 1.0, where="post", color="k", lw=1.0,
                ls=":", label="true contact")
        ax.step(ts, decisions[name][sel, leg].astype(float) * 0.9, where="post", color=c, lw=1.6,
                label=f"{name} (drawn at 0.9)")
        if i > 0:
            ax.step(ts, decisions[names[0]][sel, leg].astype(float) * 0.8, where="post",
                    color=colors[0], lw=1.0, ls="--", label=f"{names[0]} (dashed, at 0.8)")
        ax.set_ylim(-0.1, 1.2)
        ax.set_yticks([0, 1])
        ax.set_title(f"Contact decision: {name}")
        ax.legend(fontsize=7, loc="upper right", ncols=3)
    axes[-1].set_xlabel("t (s)")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, out_png, dpi)

