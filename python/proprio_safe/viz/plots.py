"""Figures of a closed-loop walk (matplotlib, Agg backend: no display needed).

:func:`plot_walk` draws the records of a :class:`~proprio_safe.experiments.walk.WalkRecorder`
and the result dict of :func:`~proprio_safe.experiments.walk.run_walk` into one PNG.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import numpy as np  # noqa: E402

from ..sim.scene import Scene  # noqa: E402

#: Records plot_walk needs (the keys of ``WalkRecorder.arrays()``) and their trailing shape.
RECORD_KEYS: dict[str, tuple[int, ...]] = {
    "t": (),
    "base_pos": (3,),
    "base_rpy": (3,),
    "base_vel_body": (3,),
    "est_pos": (3,),
    "command": (3,),
    "terrain_z": (),
}
#: Margin around the path in the top-down map, m.
MAP_MARGIN_M = 1.0
#: Grid step of the top-down height map, m (coarsened for large areas).
MAP_STEP_M = 0.02
_MAP_MAX_CELLS = 400_000
#: Window of the moving average drawn over the raw velocities, s (about 1.5 trot cycles).
SMOOTH_S = 0.5


def _check_records(records: Mapping[str, Any]) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for key, tail in RECORD_KEYS.items():
        if key not in records:
            raise ValueError(f"records.{key}: missing (expected the keys of WalkRecorder.arrays())")
        a = np.asarray(records[key], dtype=float)
        if key != "est_pos" or a.size:
            if a.ndim != 1 + len(tail) or a.shape[1:] != tail:
                raise ValueError(f"records.{key}: shape {a.shape}, expected (n, *{tail})")
        out[key] = a
    n = out["t"].shape[0]
    if n < 2:
        raise ValueError(f"records.t: {n} samples, expected at least 2")
    for key, a in out.items():
        if a.size and a.shape[0] != n:
            raise ValueError(f"records.{key}: {a.shape[0]} samples, expected {n} (as records.t)")
    return out


def _moving_average(y: np.ndarray, t: np.ndarray, window_s: float) -> np.ndarray:
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(window_s / dt))) if dt > 0 else 1
    if k <= 1 or y.shape[0] < k:
        return y
    kernel = np.ones(k) / k
    pad = k // 2
    padded = np.pad(y, (pad, k - 1 - pad), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def terrain_attitude(
    scene: Scene, xy: np.ndarray, yaw: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Roll and pitch (rad, ZYX as the body's) of a body aligned with the terrain at ``xy``
    (n, 2), m, heading ``yaw`` (n,), rad: the slope the robot stands on, in its own frame.

    Pitch is positive nose down, so walking up a slope gives a negative pitch.
    """
    n = np.asarray(scene.normal_at(xy[:, 0], xy[:, 1]), dtype=float).reshape(-1, 3)
    cy, sy = np.cos(yaw), np.sin(yaw)
    along = n[:, 0] * cy + n[:, 1] * sy  # normal component along the heading
    across = -n[:, 0] * sy + n[:, 1] * cy  # ... and along the body's left
    pitch = np.arctan2(along, n[:, 2])
    roll = np.arctan2(-across, np.hypot(along, n[:, 2]))
    return roll, pitch


def _height_map(scene: Scene, x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    step = max(MAP_STEP_M, math.sqrt((x1 - x0) * (y1 - y0) / _MAP_MAX_CELLS))
    xs = np.arange(x0, x1 + 0.5 * step, step)
    ys = np.arange(y0, y1 + 0.5 * step, step)
    gx, gy = np.meshgrid(xs, ys)
    return np.asarray(scene.height_at(gx, gy), dtype=float)


def _mark_fall(ax: Any, result: Mapping[str, Any]) -> None:
    if result.get("fell") and result.get("fell_at_s") is not None:
        ax.axvline(float(result["fell_at_s"]), color="red", lw=1.2, ls=":", label="fall")


def plot_walk(
    records: Mapping[str, Any],
    result: Mapping[str, Any],
    out_png: Union[str, os.PathLike[str]],
    scene: Optional[Scene] = None,
    *,
    size_px: tuple[int, int] = (1400, 1400),
    dpi: int = 100,
) -> Path:
    """Draws a walk: path over the terrain, velocity tracking, height, attitude, estimate error.

    Args:
        records: ``WalkRecorder.arrays()`` (truth: ``base_pos`` m, ``base_rpy`` rad,
            ``base_vel_body`` m/s in the body frame, ``terrain_z`` m; ``est_pos`` m, the
            estimator's base position (may be empty); ``command`` (vx m/s, vy m/s, yaw rate
            rad/s); ``t`` s).
        result: the ``run_walk`` result dict (scene, command, fell, mean velocity, ...).
        out_png: output PNG file; parent directories are created.
        scene: the scene walked on; with it the map shows the terrain height and the attitude
            panel the slope under the robot.
        size_px: image size (width, height), pixels.
        dpi: resolution, pixels per inch.

    Returns:
        The path of the written PNG, exactly ``size_px`` large.
    """
    rec = _check_records(records)
    w_px, h_px = size_px
    if min(w_px, h_px) < 200 or dpi <= 0:
        raise ValueError(f"size_px: {size_px!r} (expected both sides >= 200 pixels), dpi {dpi!r}")
    t = rec["t"]
    pos, rpy, vel, cmd = rec["base_pos"], rec["base_rpy"], rec["base_vel_body"], rec["command"]
    est = rec["est_pos"]
    fell = bool(result.get("fell", False))

    fig = plt.figure(figsize=(w_px / dpi, h_px / dpi), dpi=dpi)
    grid = fig.add_gridspec(4, 2, height_ratios=(1.25, 1.0, 1.0, 1.0), hspace=0.45, wspace=0.22,
                            left=0.06, right=0.97, top=0.915, bottom=0.05)

    # ---- top-down map ---------------------------------------------------------------------
    ax = fig.add_subplot(grid[0, :])
    x0, x1 = float(pos[:, 0].min()) - MAP_MARGIN_M, float(pos[:, 0].max()) + MAP_MARGIN_M
    y0, y1 = float(pos[:, 1].min()) - MAP_MARGIN_M, float(pos[:, 1].max()) + MAP_MARGIN_M
    # Widen the shorter side so the equal-aspect map fills the panel (less the colour bar).
    box = ax.get_position()
    panel_aspect = (0.95 * box.width * w_px) / (box.height * h_px)
    if (x1 - x0) / (y1 - y0) < panel_aspect:
        grow = 0.5 * ((y1 - y0) * panel_aspect - (x1 - x0))
        x0, x1 = x0 - grow, x1 + grow
    else:
        grow = 0.5 * ((x1 - x0) / panel_aspect - (y1 - y0))
        y0, y1 = y0 - grow, y1 + grow
    if scene is not None:
        hmap = _height_map(scene, x0, x1, y0, y1)
        img = ax.imshow(np.ma.masked_invalid(hmap), origin="lower", extent=(x0, x1, y0, y1),
                        cmap="terrain", interpolation="nearest", aspect="equal")
        fig.colorbar(img, ax=ax, label="terrain height (m)", fraction=0.03, pad=0.01)
    ax.plot(pos[:, 0], pos[:, 1], color="black", lw=1.6, label="trunk origin (truth)")
    if est.size:
        ax.plot(est[:, 0], est[:, 1], color="tab:red", lw=1.0, ls="--", label="estimate")
    ax.plot(pos[0, 0], pos[0, 1], "o", color="tab:green", ms=8, label="start")
    ax.plot(pos[-1, 0], pos[-1, 1], "X" if fell else "s", color="red" if fell else "tab:blue",
            ms=9, label="fall" if fell else "end")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("Top-down path over the terrain height map (world frame, m)")
    ax.legend(loc="upper left", fontsize=8, ncols=4)

    # ---- velocity tracking ----------------------------------------------------------------
    ax = fig.add_subplot(grid[1, 0])
    for i, (name, color) in enumerate((("vx", "tab:blue"), ("vy", "tab:orange"))):
        ax.plot(t, vel[:, i], color=color, lw=0.6, alpha=0.35)
        ax.plot(t, _moving_average(vel[:, i], t, SMOOTH_S), color=color, lw=1.6,
                label=f"{name} (truth, {SMOOTH_S:g} s mean)")
        ax.step(t, cmd[:, i], where="post", color=color, lw=1.2, ls="--", label=f"{name} command")
    _mark_fall(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("m/s")
    ax.set_title("Body-frame velocity vs command (m/s)")
    ax.legend(fontsize=7, ncols=2)

    ax = fig.add_subplot(grid[1, 1])
    yaw = np.unwrap(rpy[:, 2])
    yaw_rate = np.gradient(yaw, t)
    ax.plot(t, yaw_rate, color="tab:purple", lw=0.6, alpha=0.35)
    ax.plot(t, _moving_average(yaw_rate, t, SMOOTH_S), color="tab:purple", lw=1.6,
            label=f"d(yaw)/dt (truth, {SMOOTH_S:g} s mean)")
    ax.step(t, cmd[:, 2], where="post", color="tab:purple", lw=1.2, ls="--", label="command")
    _mark_fall(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("rad/s")
    ax.set_title("Yaw rate vs command (rad/s)")
    ax.legend(fontsize=7)

    # ---- height and attitude --------------------------------------------------------------
    ax = fig.add_subplot(grid[2, 0])
    ax.plot(t, pos[:, 2] - rec["terrain_z"], color="tab:green", lw=1.2,
            label="trunk origin above terrain below it")
    body_h = result.get("command", {}).get("body_height")
    if body_h is not None:
        ax.axhline(float(body_h), color="gray", ls="--", lw=1.0,
                   label="commanded body height (above support plane)")
    _mark_fall(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("m")
    ax.set_title("Base height above the terrain (m)")
    ax.legend(fontsize=7)

    ax = fig.add_subplot(grid[2, 1])
    ax.plot(t, np.degrees(rpy[:, 0]), color="tab:blue", lw=1.2, label="roll")
    ax.plot(t, np.degrees(rpy[:, 1]), color="tab:red", lw=1.2, label="pitch (+ nose down)")
    if scene is not None:
        roll_t, pitch_t = terrain_attitude(scene, pos[:, :2], rpy[:, 2])
        ax.plot(t, np.degrees(roll_t), color="tab:blue", lw=1.0, ls="--",
                label="terrain roll under base")
        ax.plot(t, np.degrees(pitch_t), color="tab:red", lw=1.0, ls="--",
                label="terrain pitch under base")
    _mark_fall(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("deg")
    ax.set_title("Trunk roll and pitch (deg) vs the slope under it")
    ax.legend(fontsize=7, ncols=2)

    # ---- side profile and estimate --------------------------------------------------------
    ax = fig.add_subplot(grid[3, 0])
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(pos[:, 0]), np.diff(pos[:, 1])))])
    ax.fill_between(s, rec["terrain_z"], np.nanmin(rec["terrain_z"]) - 0.1, color="tan",
                    alpha=0.6, label="terrain below trunk")
    ax.plot(s, pos[:, 2], color="black", lw=1.2, label="trunk origin z")
    ax.set_xlabel("distance travelled in x-y (m)")
    ax.set_ylabel("z (m)")
    ax.set_title("Side profile along the path (m)")
    ax.legend(fontsize=7)

    ax = fig.add_subplot(grid[3, 1])
    source = str(result.get("state_source", "?"))
    if est.size and np.isfinite(est).all():
        err_cm = 100.0 * (est - pos)
        for i, (name, color) in enumerate(zip("xyz", ("tab:blue", "tab:orange", "tab:green"))):
            ax.plot(t, err_cm[:, i], color=color, lw=1.0, label=f"{name}")
        note = " (control used truth)" if source == "truth" else ""
        ax.set_title(f"Estimated minus true base position (cm){note}", fontsize=10)
        ax.legend(fontsize=7, ncols=3)
    else:
        ax.text(0.5, 0.5, "no finite base estimate recorded", ha="center", va="center",
                transform=ax.transAxes)
        ax.set_title("Estimated minus true base position (cm)")
    _mark_fall(ax, result)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("cm")

    c = result.get("command", {})
    mv = result.get("mean_velocity", {})
    if fell:
        at = result.get("fell_at_s")
        outcome = "FELL" if at is None else f"FELL at {float(at):.2f} s"
    else:
        outcome = "did not fall"
    fig.suptitle(
        f"Walk on {result.get('scene', '?')}: command vx {c.get('vx', math.nan):.2f} m/s, "
        f"vy {c.get('vy', math.nan):.2f} m/s, yaw rate {c.get('yaw_rate', math.nan):.2f} rad/s, "
        f"gait {c.get('gait', '?')}; state source {source}\n"
        f"mean velocity vx {mv.get('vx', math.nan):.3f} m/s, vy {mv.get('vy', math.nan):.3f} m/s, "
        f"wz {mv.get('wz', math.nan):.3f} rad/s; "
        f"{outcome}; "
        f"sim time {result.get('sim_time_s', math.nan):.1f} s",
        fontsize=12,
    )
    path = Path(out_png)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
