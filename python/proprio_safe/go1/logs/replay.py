"""Replay of an onboard-runner log through the estimation pipeline, offline.

The runner logs the LowState it fed the controller every tick (docs/go1_logs.md). Replaying the
WALK segment through :func:`proprio_safe.estimation.replay` with the logged controller
configuration reproduces the estimates the robot computed online (the LowState values travel
as float32 on the wire, so the log holds them exactly).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ...config import ControllerConfig, config_from_dict
from ...controller import standing_position
from ...errors import ProprioSafeError
from ...estimation import replay
from ...jsonio import dumps, write_json
from ...lowlevel import LowState
from .log import read_log
from .records import RunnerState


class ReplayError(ProprioSafeError, ValueError):
    """The log has nothing to replay (no WALK segment) or is not a runner log."""


def _states(run: dict[str, Any], rows: np.ndarray) -> list[LowState]:
    return [
        LowState(
            quaternion=run["quaternion"][i].astype(float),
            gyroscope=run["gyroscope"][i].astype(float),
            accelerometer=run["accelerometer"][i].astype(float),
            q=run["q"][i].astype(float),
            dq=run["dq"][i].astype(float),
            tau_est=run["tau_est"][i].astype(float),
            foot_force=run["foot_force"][i].astype(float),
            tick=int(run["state_tick"][i]),
            wireless_remote=bytes(run["wireless_remote"][i]),
        )
        for i in rows
    ]


def replay_log(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Re-runs the estimation pipeline over the first WALK segment of a runner log.

    Returns:
        ``t`` (s), the replayed estimate arrays of :func:`proprio_safe.estimation.replay`, the
        logged online ``est_position``, and ``summary``: ticks, duration (s), the largest
        difference between replayed and online positions (m), CoM height range (m), contact
        fractions per leg.
    """
    run = read_log(path)
    if run["meta"]["kind"] != "runner":
        raise ReplayError(f"{os.fspath(path)}: a {run['meta']['kind']!r} log, expected 'runner'")
    walk = np.flatnonzero(run["runner_state"] == int(RunnerState.WALK))
    if walk.size == 0:
        raise ReplayError(f"{os.fspath(path)}: runner_state: no WALK ticks to replay")
    # The first contiguous WALK segment: the controller is reset at its first tick.
    breaks = np.flatnonzero(np.diff(walk) != 1)
    rows = walk[: breaks[0] + 1] if breaks.size else walk
    meta = run["meta"]["metadata"]
    cfg_dict = (meta.get("config") or {}).get("controller")
    config = config_from_dict(cfg_dict, source=os.fspath(path)) if cfg_dict else ControllerConfig()
    states = _states(run, rows)
    start = standing_position(states[0])
    swing = run["scheduled_swing"][rows].astype(bool) if "scheduled_swing" in run else None
    est = replay(states, start, config, swing)
    online = run["est_position"][rows].astype(float)
    diff = float(np.max(np.abs(est["position"] - online)))
    contact = np.asarray(est["contact"], dtype=bool)
    summary = {
        "log": os.fspath(path),
        "ticks": int(rows.size),
        "duration_s": float(run["t"][rows[-1]] - run["t"][rows[0]]),
        "max_abs_position_difference_to_online_m": diff,
        "com_height_min_m": float(est["position"][:, 2].min()),
        "com_height_max_m": float(est["position"][:, 2].max()),
        "contact_fraction": contact.mean(axis=0).tolist(),
        "state_source": (cfg_dict or {}).get("state_source", "estimate"),
    }
    return {"t": run["t"][rows] - run["t"][rows[0]], "online_position": online, "summary": summary,
            **est}


def write_replay(result: dict[str, Any], out_dir: str | os.PathLike[str]) -> dict[str, Path]:
    """Writes ``replay.json`` (the summary) and ``replay.png`` (CoM height, contacts, map)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    json_path = out / "replay.json"
    write_json(json_path, result["summary"], non_finite="null")
    fig, axes = plt.subplots(3, 1, figsize=(10, 11))
    t = result["t"]
    axes[0].plot(t, result["position"][:, 2], label="replayed")
    axes[0].plot(t, result["online_position"][:, 2], "--", label="online")
    axes[0].set(xlabel="time (s)", ylabel="CoM height (m)", title="Estimated trunk height")
    axes[0].legend()
    contact = np.asarray(result["contact"], dtype=float)
    axes[1].imshow(contact.T, aspect="auto", interpolation="nearest", cmap="Greys",
                   extent=(t[0], t[-1], 3.5, -0.5))
    axes[1].set(yticks=range(4), yticklabels=["FR", "FL", "RR", "RL"], xlabel="time (s)",
                title="Estimated contact (black = stance)")
    m = result["map"]
    res = float(m["resolution"])
    h = np.asarray(m["heights"])
    ny, nx = h.shape
    img = axes[2].imshow(h, origin="lower", cmap="terrain",
                         extent=(m["x0"], m["x0"] + nx * res, m["y0"], m["y0"] + ny * res))
    axes[2].plot(result["position"][:, 0], result["position"][:, 1], "r-", lw=1)
    axes[2].set(xlabel="x (m)", ylabel="y (m)", title="Terrain map (m), estimated path in red")
    fig.colorbar(img, ax=axes[2])
    fig.tight_layout()
    png = out / "replay.png"
    fig.savefig(png, dpi=90)
    plt.close(fig)
    return {"json": json_path, "png": png}


def main_replay(log: str, out: Optional[str]) -> dict[str, Any]:
    """The ``proprio-safe replay`` command: replay, print and write the summary and plot."""
    result = replay_log(log)
    out_dir = out or str(Path(log).with_suffix("")) + "_replay"
    files = write_replay(result, out_dir)
    print(dumps(result["summary"], non_finite="null"))
    print(f"wrote {files['json']} and {files['png']}")
    return result
