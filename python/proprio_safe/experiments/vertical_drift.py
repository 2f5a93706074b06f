"""Where the vertical odometry's drift could come from, measured on the truth of a recording
(issue 11, docs/foot_sink.md, "Two handoffs measured before building them").

On ground walked for the first time the trunk height estimate is a chain: each new stance foot
is placed with the trunk of its moment and then carries the trunk on. Whatever a link of the
chain gets wrong on average accumulates, so a candidate reference for a stance foot's height is
worth building only if its per-link bias is far below the drift budget (2 cm over 60 s at 1 m/s:
~0.1 mm per stance). Two candidates, scored from the simulator's truth alone:

- :func:`chain_link_bias`: a hind foot measured against the ground its same-side front foot
  stood on before (the trot revisits it every stride). The link's bias is the front foot's mean
  true centre height over its vertical window less the hind foot's over its own: on flat ground
  both stand on the same ground, so any difference is what such a chain adds per link.
- :func:`contact_to_contact_motion`: a foot held from its first to its last true contact tick,
  both unloaded. The net true centre motion between them is what such a hold adds per stance.

The vertical windows are the estimator's (``rust/src/estimator/stance.rs``): a stance leg's
window opens when its force first reaches the force its previous stance ended with, and closes
with the stance. Legs are in the order FR, FL, RR, RL; heights in m, world frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ..config import ControllerConfig
from ..estimation import replay
from .recording import Recording

#: Front leg -> hind leg of the same side (FR -> RR, FL -> RL).
SIDES = ((0, 2), (1, 3))
#: Leg names in the estimator's order.
LEG_NAMES = ("FR", "FL", "RR", "RL")
#: Stances or windows shorter than this (ticks) are touches, not stances.
MIN_STANCE_TICKS = 30


@dataclass(frozen=True)
class Window:
    """One vertical window of one leg: ticks ``start`` (the window opens) to ``end`` (the first
    tick after the stance), and the ticks it spans."""

    leg: int
    start: int
    end: int


def vertical_windows(stance: np.ndarray, force: np.ndarray) -> list[Window]:
    """The estimator's vertical windows over a recording.

    Args:
        stance: (T, 4) bool, the leg is in stance (in contact and not swung by the controller).
        force: (T, 4) normal force readings (any unit; the rule compares a leg's readings with
            each other).

    Returns:
        Every window that closed before the end, in the order they close.
    """
    stance = np.asarray(stance, dtype=bool)
    force = np.asarray(force, dtype=float)
    if stance.ndim != 2 or stance.shape[1] != 4 or force.shape != stance.shape:
        raise ValueError(f"stance, force: expected two (T, 4) arrays, got {stance.shape} and "
                         f"{force.shape}")
    release = np.zeros(4)
    last = np.zeros(4)
    opened: list[Optional[int]] = [None] * 4
    out: list[Window] = []
    for k in range(stance.shape[0]):
        for leg in range(4):
            if stance[k, leg]:
                if opened[leg] is None and force[k, leg] >= release[leg]:
                    opened[leg] = k
                last[leg] = force[k, leg]
            elif k > 0 and stance[k - 1, leg]:
                release[leg] = last[leg]
                start = opened[leg]
                if start is not None:
                    out.append(Window(leg, start, k))
                opened[leg] = None
    return out


def chain_link_bias(foot_pos: np.ndarray, windows: list[Window], dt: float) -> dict[str, Any]:
    """Per side, the bias of measuring each hind foot against the ground its front foot mapped.

    Each hind window is linked to the earlier front window of its side whose foot landed
    nearest in xy; windows shorter than :data:`MIN_STANCE_TICKS` (touches, the first tick of a
    recording) are left out. Bias = front mean true centre height over its window - hind mean
    over its own (m): positive means such a chain would place the trunk too high, every link.

    Args:
        foot_pos: (T, 4, 3) true foot centres, world, m.
        windows: the vertical windows (:func:`vertical_windows`).
        dt: tick length, s.

    Returns:
        ``{"FR->RR": {...}, "FL->RL": {...}}`` with ``links``, ``bias_mean_m``, ``bias_sd_m``,
        ``xy_distance_mean_m`` (hind landing to front landing) and ``gap_mean_s`` (front window
        opening to hind window opening); ``links`` 0 and NaN figures when a side has none.
    """
    foot_pos = np.asarray(foot_pos, dtype=float)
    by_leg: list[list[tuple[int, float, np.ndarray]]] = [[] for _ in range(4)]
    for w in windows:
        if w.end - w.start < MIN_STANCE_TICKS:
            continue
        z = float(np.mean(foot_pos[w.start:w.end, w.leg, 2]))
        by_leg[w.leg].append((w.start, z, foot_pos[w.start, w.leg, :2]))
    out: dict[str, Any] = {}
    for front, hind in SIDES:
        bias, dist, gap = [], [], []
        for start, z_hind, xy_hind in by_leg[hind]:
            earlier = [f for f in by_leg[front] if f[0] < start]
            if not earlier:
                continue
            f_start, z_front, xy_front = min(
                earlier, key=lambda f: float(np.linalg.norm(f[2] - xy_hind)))
            bias.append(z_front - z_hind)
            dist.append(float(np.linalg.norm(xy_front - xy_hind)))
            gap.append((start - f_start) * dt)
        b = np.asarray(bias)
        out[f"{LEG_NAMES[front]}->{LEG_NAMES[hind]}"] = {
            "links": len(b),
            "bias_mean_m": float(b.mean()) if b.size else float("nan"),
            "bias_sd_m": float(b.std()) if b.size else float("nan"),
            "xy_distance_mean_m": float(np.mean(dist)) if dist else float("nan"),
            "gap_mean_s": float(np.mean(gap)) if gap else float("nan"),
        }
    return out


def contact_to_contact_motion(foot_pos: np.ndarray, contact: np.ndarray) -> dict[str, Any]:
    """Net true centre motion of each stance foot from its first to its last contact tick.

    Args:
        foot_pos: (T, 4, 3) true foot centres, world, m.
        contact: (T, 4) bool, true foot-terrain contact.

    Returns:
        ``stances`` (at least :data:`MIN_STANCE_TICKS` long, ended before the recording),
        ``mean_m`` (last - first), ``sd_m`` and ``sem_m`` (standard error of the mean).
    """
    foot_pos = np.asarray(foot_pos, dtype=float)
    contact = np.asarray(contact, dtype=bool)
    motion = []
    for leg in range(4):
        c = contact[:, leg].astype(np.int8)
        starts = np.flatnonzero(np.diff(c) == 1) + 1
        ends = np.flatnonzero(np.diff(c) == -1) + 1
        for s in starts:
            later = ends[ends > s]
            if later.size and later[0] - s >= MIN_STANCE_TICKS:
                motion.append(foot_pos[later[0] - 1, leg, 2] - foot_pos[s, leg, 2])
    m = np.asarray(motion)
    n = m.size
    return {
        "stances": int(n),
        "mean_m": float(m.mean()) if n else float("nan"),
        "sd_m": float(m.std()) if n else float("nan"),
        "sem_m": float(m.std() / np.sqrt(n)) if n else float("nan"),
    }


def vertical_drift_study(
    recording: Recording, config: Optional[ControllerConfig] = None
) -> dict[str, Any]:
    """Both candidates on one recording. The vertical windows are the estimator's own: its
    contact decisions from a replay of the stream with ``config`` (the recording's), the
    controller's swing schedule and the recorded force readings (ideal sensors: the loads up to
    their noise). The simulator's contact flickers within a stance, which would split windows.

    Returns:
        ``chain_link_bias`` (:func:`chain_link_bias`) and ``contact_to_contact``
        (:func:`contact_to_contact_motion`, on the true contacts).
    """
    contact = replay(recording.states, recording.start, config,
                     recording.scheduled_swing)["contact"].astype(bool)
    windows = vertical_windows(contact & ~recording.scheduled_swing, recording.foot_force)
    return {
        "chain_link_bias": chain_link_bias(recording.foot_pos, windows, recording.dt),
        "contact_to_contact": contact_to_contact_motion(recording.foot_pos,
                                                        recording.foot_contact),
    }
