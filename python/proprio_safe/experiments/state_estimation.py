"""State estimation experiment (paper Sec. V-C): trunk height with and without terrain information.

For each seed the Go1 trots across ``slope_switches`` (flat, 10 deg up/down, 15 deg up/down) and
the LowState stream is recorded once; the coupled estimator (plane and contact probability in the
foot-height measurements, fused contact) and the decoupled one (flat ground, force-only contact)
are then replayed on that same stream. The recording walks on the true base state
(``state_source="truth"``), so both estimators see the identical motion whatever their errors;
the estimators themselves only ever see the LowStates.

Scores per run: MAE of the trunk height z (the paper reports vertical motion only) and the
variance of the z error within the run. Across runs:

- MAE reduction, % = 100 (1 - mean_runs MAE_coupled / mean_runs MAE_decoupled);
- variance reduction, % = 100 (1 - Var_c / Var_d) for three variances of the z error:
  ``pooled`` (over every tick of every run: the acceptance measure), ``within_run`` (the mean
  over runs of the variance inside one run) and ``mae_across_runs`` (the sample variance over
  runs of the per-run MAE).

Why the pooled variance is the acceptance measure: the paper's "error variance across
experiments" is the variance of the estimation error over its ten experiments. In simulation the
runs differ only by the sensor-noise seed and (recorded on the true base state) walk the same
path, so the decoupled estimator's per-run MAE, set by the flat-ground assumption on the same
hills, is the same to 1e-3 cm in every run: the variance of the per-run MAEs is ~0 for the
baseline and its ratio says nothing about the estimators. The pooled variance is defined however
alike the runs are, and equals the within-run variance plus the variance of the run means.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any, Iterable, Optional

import numpy as np

from ..config import ControllerConfig, EstimatorConfig
from ..controller import Command
from .recording import record_walk, replay_recording

SCENE = "slope_switches"
#: Trot at 0.4 m/s for 25 s: about 10 m, over all the slope switches (they end at x = 9.4 m).
COMMAND = Command(vx=0.4)
SECONDS = 25.0
MODES = ("coupled", "decoupled")
#: Acceptance: minimum reductions, % (paper: 64.8 % and 47.2 %).
TARGET_MAE_REDUCTION_PCT = 50.0
TARGET_VARIANCE_REDUCTION_PCT = 40.0


def _mode_config(mode: str) -> ControllerConfig:
    return ControllerConfig(estimator=dataclasses.replace(EstimatorConfig(), mode=mode))


def _reduction_pct(ours: float, baseline: float) -> float:
    return 100.0 * (1.0 - ours / baseline) if baseline > 0 else math.nan


def run_state_experiment(
    seeds: Iterable[int] = range(10),
    out_dir: Optional[str | os.PathLike[str]] = None,
    *,
    seconds: float = SECONDS,
) -> dict[str, Any]:
    """Runs the state estimation experiment (see the module docs).

    Args:
        seeds: one run per seed (sensor noise, biases).
        out_dir: when given, ``state_heights.png`` (first run's height profiles and the per-run
            MAEs) is written there.
        seconds: duration of each walk, s.

    Returns:
        ``runs`` (per seed: ``fell``, and per mode ``z_mae_m``, ``z_error_var_m2``,
        ``z_error_mean_m``, ``z_error_max_m``), ``summary`` per mode (mean MAE and the three
        variances, m^2), ``mae_reduction_pct``, ``variance_reduction_pct`` per variance
        (``pooled_var`` is the acceptance measure), ``acceptance`` and ``figures``.
    """
    seeds = [int(s) for s in seeds]
    if len(seeds) < 2:
        raise ValueError(f"seeds: {seeds!r} (expected at least 2 runs for a variance)")
    done = [run_state_seed(seed, seconds) for seed in seeds]
    return state_results([run for run, _ in done], done[0][1], out_dir)


def run_state_seed(seed: int, seconds: float = SECONDS) -> tuple[dict[str, Any], dict[str, Any]]:
    """One run of the experiment (independent of the others, e.g. in its own process): the
    run's scores and its height profiles (``t``, ``true_z``, ``z`` per mode, ``terrain``,
    ``seed``) for the figure."""
    truth_cfg = ControllerConfig(state_source="truth")
    rec = record_walk(SCENE, COMMAND, seconds, seed=seed, config=truth_cfg)
    run: dict[str, Any] = {"seed": seed, "fell": rec.fell,
                           "seconds": float(rec.t[-1] + rec.dt), "ticks": len(rec.states),
                           "distance_m": float(rec.base_pos[-1, 0] - rec.base_pos[0, 0])}
    z_est: dict[str, np.ndarray] = {}
    for mode in MODES:
        rep = replay_recording(rec, _mode_config(mode))
        e = rep.position[:, 2] - rec.base_pos[:, 2]
        z_est[mode] = rep.position[:, 2]
        run[mode] = {
            "z_mae_m": float(np.mean(np.abs(e))),
            "z_error_var_m2": float(np.var(e)),
            "z_error_mean_m": float(np.mean(e)),
            "z_error_max_m": float(np.max(np.abs(e))),
        }
    terrain = np.asarray(rec.scene.height_at(rec.base_pos[:, 0], rec.base_pos[:, 1]))
    profile = {"t": rec.t, "true_z": rec.base_pos[:, 2], "z": z_est, "terrain": terrain,
               "seed": seed}
    return run, profile


def state_results(
    runs: list[dict[str, Any]],
    first: Optional[dict[str, Any]],
    out_dir: Optional[str | os.PathLike[str]] = None,
) -> dict[str, Any]:
    """The results of :func:`run_state_experiment` from its runs (of :func:`run_state_seed`, at
    least 2) and the profiles ``first`` drawn in the figure (written to ``out_dir``)."""
    if len(runs) < 2:
        raise ValueError(f"runs: {len(runs)} (expected at least 2 runs for a variance)")
    seeds = [r["seed"] for r in runs]
    summary = {}
    for mode in MODES:
        mae = np.array([r[mode]["z_mae_m"] for r in runs])
        within = np.array([r[mode]["z_error_var_m2"] for r in runs])
        mean = np.array([r[mode]["z_error_mean_m"] for r in runs])
        # pooled variance of equal-length runs: mean within-run variance + variance of the means
        weights = np.array([r["ticks"] for r in runs], dtype=float)
        grand = float(np.average(mean, weights=weights))
        pooled = float(np.average(within + (mean - grand) ** 2, weights=weights))
        summary[mode] = {
            "mae_mean_m": float(np.mean(mae)),
            "pooled_var_m2": pooled,
            "within_run_var_mean_m2": float(np.mean(within)),
            "mae_var_across_runs_m2": float(np.var(mae, ddof=1)),
        }
    c, d = summary["coupled"], summary["decoupled"]
    results: dict[str, Any] = {
        "experiment": "state",
        "scene": SCENE,
        "seeds": seeds,
        "command_vx": COMMAND.vx,
        "recording_state_source": "truth",
        "runs": runs,
        "summary": summary,
        "mae_reduction_pct": _reduction_pct(c["mae_mean_m"], d["mae_mean_m"]),
        "variance_reduction_pct": {
            key: _reduction_pct(c[f"{key}_m2"], d[f"{key}_m2"])
            for key in ("pooled_var", "within_run_var_mean", "mae_var_across_runs")
        },
        "variance_measure_for_acceptance": "pooled_var",
        "any_fell": any(r["fell"] for r in runs),
    }
    var_red = results["variance_reduction_pct"]["pooled_var"]
    results["acceptance"] = {
        "mae_reduction_pct": {
            "value": results["mae_reduction_pct"], "target": TARGET_MAE_REDUCTION_PCT,
            "passed": bool(results["mae_reduction_pct"] >= TARGET_MAE_REDUCTION_PCT)},
        "variance_reduction_pct": {
            "value": var_red, "target": TARGET_VARIANCE_REDUCTION_PCT,
            "passed": bool(var_red >= TARGET_VARIANCE_REDUCTION_PCT)},
    }
    if out_dir is not None and first is not None:
        from ..viz.estimation_plots import plot_state_heights

        path = plot_state_heights(
            first["t"], first["true_z"],
            {"coupled (with terrain information)": first["z"]["coupled"],
             "decoupled (flat ground, force-only contact)": first["z"]["decoupled"]},
            first["terrain"], Path(out_dir) / "state_heights.png",
            mae_table={m: [r[m]["z_mae_m"] for r in runs] for m in MODES},
            run_labels=[str(r["seed"]) for r in runs],
            title=f"Trunk height estimation on {SCENE} (profiles: seed {first['seed']})",
        )
        results["figures"] = [str(path)]
    return results


def format_table(results: dict[str, Any]) -> str:
    """A text table of the state experiment."""
    lines = [
        f"state estimation on {results['scene']} ({len(results['runs'])} runs, recorded on the "
        "true base state; both estimators replayed on the same LowStates)",
        f"{'seed':>4s} {'fell':>5s} {'dist':>5s} {'MAE c':>7s} {'MAE d':>7s} {'var c':>9s} "
        f"{'var d':>9s} {'max c':>6s} {'max d':>6s}",
        f"{'':>4s} {'':>5s} {'m':>5s} {'cm':>7s} {'cm':>7s} {'cm^2':>9s} {'cm^2':>9s} "
        f"{'cm':>6s} {'cm':>6s}",
    ]
    for r in results["runs"]:
        c, d = r["coupled"], r["decoupled"]
        lines.append(
            f"{r['seed']:4d} {str(r['fell']):>5s} {r['distance_m']:5.2f} "
            f"{100 * c['z_mae_m']:7.3f} {100 * d['z_mae_m']:7.3f} "
            f"{1e4 * c['z_error_var_m2']:9.4f} {1e4 * d['z_error_var_m2']:9.4f} "
            f"{100 * c['z_error_max_m']:6.2f} {100 * d['z_error_max_m']:6.2f}"
        )
    s = results["summary"]
    for mode in MODES:
        lines.append(
            f"{mode:9s}: mean MAE {100 * s[mode]['mae_mean_m']:.3f} cm; z-error variance: "
            f"pooled {1e4 * s[mode]['pooled_var_m2']:.4f} cm^2, mean within-run "
            f"{1e4 * s[mode]['within_run_var_mean_m2']:.4f} cm^2; variance of the per-run MAE "
            f"{1e4 * s[mode]['mae_var_across_runs_m2']:.3e} cm^2"
        )
    v = results["variance_reduction_pct"]
    lines.append(f"MAE reduction {results['mae_reduction_pct']:.1f} % (paper 64.8 %); variance "
                 f"reduction (paper 47.2 %): pooled {v['pooled_var']:.1f} % (acceptance), "
                 f"within-run {v['within_run_var_mean']:.1f} %, of the per-run MAE "
                 f"{v['mae_var_across_runs']:.1f} %")
    for key, a in results["acceptance"].items():
        lines.append(f"  {key:24s} {a['value']:7.1f} >= {a['target']:<5g} "
                     f"{'PASS' if a['passed'] else 'FAIL'}")
    return "\n".join(lines)
