"""Contact estimation experiment (paper Sec. V-B): pseudo-contacts with and without terrain
information.

A pseudo-contact is a foot on the ground whose force reading stays below the detection threshold.
The sensor model injects them (:class:`~proprio_safe.sim.SensorConfig`: in a random part of a
share of the stance phases the reading is capped at 2 units, under Table II's F_mid = 5). One
walk is recorded with the controller on its own estimates; the stream is replayed with

- ``terrain-informed``: the coupled estimator's fused contact, P(c) = k_pos P_pos + k_force
  P_force (paper eq. 3-6) with the hysteresis of :mod:`proprio_safe.config` (contact begins
  with force evidence, the distance to the support plane carries it through a drop-out);
- ``force-only``: the decoupled estimator, whose contact is P_force >= 0.5 alone (Table II
  sigmoid). The Python configuration has no key that selects the contact source on its own
  (the decoupled mode implies force-only contact), so the force-only decision is also computed
  here from the recorded readings with the Table II sigmoid as a documented reference and
  checked against the replay.

Scores against the true (MuJoCo) foot contact: the fraction of true stance time each method
recovers, overall and inside the pseudo-contact windows, swing time wrongly in contact, and the
number of drop-outs (contact lost and found again) per true stance phase.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Optional

import numpy as np

from ..config import ContactConfig, ControllerConfig, EstimatorConfig
from ..controller import Command
from ..sim import SensorConfig
from .recording import record_walk, replay_recording

SCENE = "paper_slopes"
#: 15 s at 0.4 m/s: flat ground, the 10 deg slope and the platform.
COMMAND = Command(vx=0.4)
SECONDS = 15.0
#: Pseudo-contacts in half the stance phases, 20-60 ms after touchdown, lasting 30-80 ms (a trot
#: stance lasts 170 ms).
PSEUDO_CONTACTS = SensorConfig(
    pseudo_contact_prob=0.5,
    pseudo_contact_delay_s=(0.02, 0.06),
    pseudo_contact_duration_s=(0.03, 0.08),
)
#: Acceptance: minimum fraction of true stance time recovered with terrain information.
TARGET_STANCE_RECALL = 0.90
VARIANTS = ("terrain-informed", "force-only")


def force_only_reference(force: np.ndarray, contact: Optional[ContactConfig] = None) -> np.ndarray:
    """Force-only contact decision from foot-force readings (T, 4), sensor units: P_force =
    sigmoid(sigma_force (force_scale F - F_mid)) >= 0.5 (paper eq. 6, Table II values)."""
    c = contact or ContactConfig()
    p = 1.0 / (1.0 + np.exp(-c.sigma_force * (c.force_scale * force - c.f_mid)))
    return p >= 0.5


def _dropouts_per_stance(true_c: np.ndarray, est: np.ndarray) -> float:
    """Contact losses (estimate 1 -> 0) inside true stance, per true stance phase."""
    stance_starts = int(np.sum(true_c[1:] & ~true_c[:-1]) + np.sum(true_c[0]))
    losses = int(np.sum(est[:-1] & ~est[1:] & true_c[1:] & true_c[:-1]))
    return losses / stance_starts if stance_starts else math.nan


def score_contact(true_c: np.ndarray, pseudo: np.ndarray, est: np.ndarray) -> dict[str, Any]:
    """Recall of true stance (overall, in pseudo-contact windows, per leg), swing false positives
    and drop-outs per stance of one decision array (T, 4) against the truth (T, 4)."""
    in_pseudo = true_c & pseudo
    swing = ~true_c
    return {
        "stance_recall": float(np.sum(est & true_c) / max(1, np.sum(true_c))),
        "pseudo_contact_recall": float(np.sum(est & in_pseudo) / max(1, np.sum(in_pseudo))),
        "normal_stance_recall": float(
            np.sum(est & true_c & ~pseudo) / max(1, np.sum(true_c & ~pseudo))),
        "stance_recall_per_leg": [
            float(np.sum(est[:, i] & true_c[:, i]) / max(1, np.sum(true_c[:, i])))
            for i in range(true_c.shape[1])
        ],
        "swing_false_positive": float(np.sum(est & swing) / max(1, np.sum(swing))),
        "dropouts_per_stance": float(np.mean(
            [_dropouts_per_stance(true_c[:, i], est[:, i]) for i in range(true_c.shape[1])])),
    }


def run_contact_experiment(
    seed: int = 0,
    out_dir: Optional[str | os.PathLike[str]] = None,
    *,
    seconds: float = SECONDS,
    sensors: SensorConfig = PSEUDO_CONTACTS,
) -> dict[str, Any]:
    """Runs the contact estimation experiment (see the module docs).

    Args:
        seed: seed of the sensor noise and of the pseudo-contact draws.
        out_dir: when given, ``contact.png`` (one leg: force reading, pseudo-contact windows and
            both decisions vs truth) is written there.
        seconds: duration of the walk, s.
        sensors: the sensor model with its pseudo-contact settings.

    Returns:
        ``true_stance_s`` and ``pseudo_contact_s`` (leg-seconds), per variant the scores of
        :func:`score_contact`, ``force_only_reference_agreement`` (fraction of leg-ticks where the
        replayed force-only decision equals the Python reference), ``acceptance``, ``figures``.
    """
    rec = record_walk(SCENE, COMMAND, seconds, seed=seed, sensors=sensors)
    configs = {
        "terrain-informed": ControllerConfig(),
        "force-only": ControllerConfig(
            estimator=dataclasses.replace(EstimatorConfig(), mode="decoupled")),
    }
    decisions = {name: replay_recording(rec, cfg).contact for name, cfg in configs.items()}
    reference = force_only_reference(rec.foot_force)
    true_c, pseudo = rec.foot_contact, rec.pseudo_contact
    results: dict[str, Any] = {
        "experiment": "contact",
        "scene": SCENE,
        "seed": seed,
        "seconds": float(rec.t[-1] + rec.dt),
        "fell": rec.fell,
        "pseudo_contact_settings": {
            "prob": sensors.pseudo_contact_prob,
            "delay_s": list(sensors.pseudo_contact_delay_s),
            "duration_s": list(sensors.pseudo_contact_duration_s),
            "ceiling": sensors.pseudo_contact_ceiling,
        },
        "true_stance_s": float(np.sum(true_c) * rec.dt),
        "pseudo_contact_s": float(np.sum(true_c & pseudo) * rec.dt),
        "variants": {name: score_contact(true_c, pseudo, d) for name, d in decisions.items()},
        "force_only_python_reference": score_contact(true_c, pseudo, reference),
        "force_only_reference_agreement": float(np.mean(decisions["force-only"] == reference)),
    }
    recall = results["variants"]["terrain-informed"]["stance_recall"]
    results["acceptance"] = {
        "terrain_informed_stance_recall": {
            "value": recall, "target": TARGET_STANCE_RECALL, "op": ">=",
            "passed": bool(recall >= TARGET_STANCE_RECALL)},
    }
    if out_dir is not None:
        from ..viz.estimation_plots import plot_contact

        path = plot_contact(rec.t, rec.foot_force, true_c, pseudo,
                            {"with terrain information (fused)": decisions["terrain-informed"],
                             "force only": decisions["force-only"]},
                            Path(out_dir) / "contact.png", leg=0, f_mid=ContactConfig().f_mid)
        results["figures"] = [str(path)]
    return results


def format_table(results: dict[str, Any]) -> str:
    """A text table of the contact experiment."""
    lines = [
        f"contact estimation on {results['scene']} (seed {results['seed']}, "
        f"{results['seconds']:.1f} s, fell {results['fell']}): true stance "
        f"{results['true_stance_s']:.2f} leg-s, of it pseudo-contact "
        f"{results['pseudo_contact_s']:.2f} leg-s",
        f"{'variant':26s} {'stance':>7s} {'pseudo':>7s} {'normal':>7s} {'swingFP':>7s} "
        f"{'drop/st':>7s}",
    ]
    rows = dict(results["variants"])
    rows["force-only (Python ref.)"] = results["force_only_python_reference"]
    for name, v in rows.items():
        lines.append(f"{name:26s} {v['stance_recall']:7.3f} {v['pseudo_contact_recall']:7.3f} "
                     f"{v['normal_stance_recall']:7.3f} {v['swing_false_positive']:7.3f} "
                     f"{v['dropouts_per_stance']:7.3f}")
    lines.append(f"force-only replay vs Python reference agreement: "
                 f"{results['force_only_reference_agreement']:.4f}")
    for key, a in results["acceptance"].items():
        lines.append(f"  {key:32s} {a['value']:6.3f} >= {a['target']:<5g} "
                     f"{'PASS' if a['passed'] else 'FAIL'}")
    return "\n".join(lines)
