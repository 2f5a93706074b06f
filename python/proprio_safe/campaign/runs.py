"""One run: a row in, a flat result row out (a pure function of the row: same row, same
numbers, except the timing columns of :data:`TIMING_COLUMNS`).

A run that raises becomes a row with ``status = "error"`` and the exception in ``error``; the
backends add ``"timeout"`` rows (the run took longer than ``campaign.timeout_s``) and
``"error"`` rows for workers that died.
"""

from __future__ import annotations

import math
import os
import socket
import time
import traceback
from typing import Any, Callable, Mapping, Optional

from .inputs import cliff_options, config_of, route_of, scene_of, sensors_of, stairs_options
from .spec import RunRow

#: The metric columns and their kinds, in table order. Units: s, m, m/s, rad/s, deg, N m, N.
METRICS: tuple[tuple[str, str], ...] = (
    ("fell", "bool"),
    ("fell_at_s", "float"),
    ("sim_time_s", "float"),
    ("mean_vx", "float"),
    ("mean_vy", "float"),
    ("mean_wz", "float"),
    ("base_height_mean_m", "float"),
    ("final_x", "float"),
    ("final_y", "float"),
    ("final_z", "float"),
    ("max_abs_torque_nm", "float"),
    ("torque_saturations", "int"),
    ("qp_relaxed_count", "int"),
    ("mpc_solves", "int"),
    ("est_pos_mae_x_m", "float"),
    ("est_pos_mae_y_m", "float"),
    ("est_pos_mae_z_m", "float"),
    ("est_vel_mae_x_mps", "float"),
    ("est_vel_mae_y_mps", "float"),
    ("est_vel_mae_z_mps", "float"),
    ("plane_angle_error_deg", "float"),
    ("contact_accuracy", "float"),
    ("map_rmse_m", "float"),
    ("map_coverage", "float"),
    ("hazard_detected", "bool"),
    ("min_margin_to_edge_m", "float"),
    ("cbf_active_fraction", "float"),
    ("max_pitch_roll_error_deg", "float"),
    # cliff runs only (paper Sec. V-D): truth margins to the front and left edges per phase
    ("cliff_fell_phase", "str"),
    ("approach_min_margin_m", "float"),
    ("approach_min_foot_margin_m", "float"),
    ("approach_final_speed_mps", "float"),
    ("approach_hazard_fraction", "float"),
    ("left_min_margin_m", "float"),
    ("left_min_foot_margin_m", "float"),
    ("left_final_speed_mps", "float"),
    ("left_hazard_fraction", "float"),
    ("max_abs_force_n", "float"),
    # stairs runs only (docs/stairs.md): ended on the far level, swing feet that touched the
    # terrain early in their swing, and the status counters of the stairs' mechanisms
    ("reached", "bool"),
    ("scuffs", "int"),
    ("swing_raises", "int"),
    ("step_touchdowns", "int"),
    ("ground_probes", "int"),
    ("ground_misses", "int"),
    ("steps_down_found", "int"),
    ("plane_misfit_ticks", "int"),
    # timing (depend on the machine and its load)
    ("mpc_solve_ms_median", "float"),
    ("mpc_solve_ms_p99", "float"),
    ("mpc_solve_ms_max", "float"),
    ("realtime_factor", "float"),
)

#: Bookkeeping columns every row has, after the metrics.
BOOKKEEPING: tuple[tuple[str, str], ...] = (
    ("status", "str"),
    ("error", "str"),
    ("attempts", "int"),
    ("wall_s", "float"),
    ("worker", "str"),
    ("finished_at", "float"),
)

#: Columns that measure the machine rather than the run: excluded when rows are compared.
TIMING_COLUMNS = frozenset({"mpc_solve_ms_median", "mpc_solve_ms_p99", "mpc_solve_ms_max",
                            "realtime_factor", "wall_s", "worker", "finished_at", "attempts"})

STATUSES = ("ok", "error", "timeout")


def _num(v: Any) -> Optional[float]:
    """A finite float, or None (NaN and missing values are nulls in the table)."""
    if v is None or isinstance(v, bool):
        return None
    v = float(v)
    return v if math.isfinite(v) else None


#: The counters of a ``run_stairs`` result that are columns as they are.
STAIRS_COUNTERS = ("scuffs", "swing_raises", "step_touchdowns", "ground_probes", "ground_misses",
                   "steps_down_found", "plane_misfit_ticks")


def flatten_stairs(result: Mapping[str, Any]) -> dict[str, Any]:
    """The metric columns of a ``run_stairs`` result dict (the walk's other metrics are not in
    it: their columns stay null)."""
    out: dict[str, Any] = {
        "fell": bool(result["fell"]),
        "fell_at_s": _num(result["fell_at_s"]),
        "reached": bool(result["reached"]),
        "realtime_factor": _num(result.get("realtime_factor")),
    }
    for axis, name in enumerate("xyz"):
        out[f"final_{name}"] = _num(result["final_position"][axis])
    for name in STAIRS_COUNTERS:
        out[name] = int(result[name])
    return out


def flatten_result(result: Mapping[str, Any]) -> dict[str, Any]:
    """The metric columns of a ``run_walk`` / ``run_cliff`` / ``run_stairs`` result dict."""
    if "scuffs_per_leg" in result:
        return flatten_stairs(result)
    v, ms = result["mean_velocity"], result["mpc_solve_ms"]
    est, safety = result["estimation"], result["safety"]
    out: dict[str, Any] = {
        "fell": bool(result["fell"]),
        "fell_at_s": _num(result["fell_at_s"]),
        "sim_time_s": _num(result["sim_time_s"]),
        "mean_vx": _num(v["vx"]),
        "mean_vy": _num(v["vy"]),
        "mean_wz": _num(v["wz"]),
        "base_height_mean_m": _num(result["base_height_mean_m"]),
        "max_abs_torque_nm": _num(result["max_abs_torque_nm"]),
        "torque_saturations": int(result["torque_saturations"]),
        "qp_relaxed_count": int(result["qp_relaxed_count"]),
        "mpc_solves": int(ms["count"]),
        "plane_angle_error_deg": _num(est["plane_angle_error_deg_mean"]),
        "contact_accuracy": _num(est["contact_accuracy"]),
        "map_rmse_m": _num(est["map_rmse_m"]),
        "map_coverage": _num(est["map_coverage"]),
        "hazard_detected": bool(safety["hazard_detected"]),
        "min_margin_to_edge_m": _num(safety["min_margin_to_edge_m"]),
        "cbf_active_fraction": _num(safety["cbf_active_fraction"]),
        "max_pitch_roll_error_deg": _num(safety["max_pitch_roll_error_deg"]),
        "mpc_solve_ms_median": _num(ms["median"]),
        "mpc_solve_ms_p99": _num(ms["p99"]),
        "mpc_solve_ms_max": _num(ms["max"]),
        "realtime_factor": _num(result["realtime_factor"]),
    }
    for axis, name in enumerate("xyz"):
        out[f"final_{name}"] = _num(result["final_position"][axis])
        out[f"est_pos_mae_{name}_m"] = _num(est["base_position_mae_m"][axis])
        out[f"est_vel_mae_{name}_mps"] = _num(est["base_velocity_mae_mps"][axis])
    cliff = result.get("cliff")
    if cliff is not None:
        out["cliff_fell_phase"] = cliff["fell_phase"]
        out["max_abs_force_n"] = _num(cliff["max_abs_force_n"])
        for phase in ("approach", "left"):
            p = cliff[phase]
            out[f"{phase}_min_margin_m"] = _num(p.get("min_margin_to_edge_m"))
            out[f"{phase}_min_foot_margin_m"] = _num(
                min(p["min_foot_margin_front_m"], p["min_foot_margin_left_m"])
                if "min_foot_margin_front_m" in p else None
            )
            out[f"{phase}_final_speed_mps"] = _num(p.get("final_speed_mps"))
            out[f"{phase}_hazard_fraction"] = _num(p.get("hazard_fraction"))
    return out


def run_experiment(row: RunRow) -> dict[str, Any]:
    """Runs the experiment of ``row`` and returns its raw result dict."""
    params, ctx = row.params, row.context
    config = config_of(params, ctx)
    seed = int(params.get("seed", 0))
    if ctx["experiment"] == "cliff":
        from ..experiments.safety import run_cliff

        return run_cliff(seed=seed, config=config, **cliff_options(params))
    if ctx["experiment"] == "stairs":
        from ..experiments.stairs import run_stairs

        return run_stairs(seed=seed, config=config, **stairs_options(params))
    from ..experiments.walk import run_walk

    route, seconds = route_of(params, ctx)
    return run_walk(scene_of(params, ctx), route=route, seconds=seconds, config=config,
                    seed=seed, sensors=sensors_of(params, ctx))


def worker_name() -> str:
    """``host:pid`` of the process running a run."""
    return f"{socket.gethostname()}:{os.getpid()}"


def base_row(row: RunRow) -> dict[str, Any]:
    """The identity and spec columns of ``row``."""
    return {"run_id": row.run_id, "index": row.index, **row.params}


def failure_row(row: RunRow, status: str, error: str, *, attempts: int = 1,
                wall_s: Optional[float] = None, worker: str = "") -> dict[str, Any]:
    """The result row of a run that did not finish (``status`` "error" or "timeout")."""
    return {**base_row(row), "status": status, "error": error, "attempts": attempts,
            "wall_s": wall_s, "worker": worker, "finished_at": time.time()}


def run_row(row: RunRow, experiment: Callable[[RunRow], dict[str, Any]] = run_experiment,
            ) -> dict[str, Any]:
    """The result row of ``row``: spec columns, metrics, ``status`` "ok" (or "error" with the
    exception's last traceback line in ``error``), wall time and worker."""
    t0 = time.perf_counter()
    try:
        metrics = flatten_result(experiment(row))
        status, error = "ok", ""
    except Exception as e:  # a failed run is a row, never a lost run
        metrics = {}
        status = "error"
        error = "".join(traceback.format_exception_only(type(e), e)).strip()
    return {**base_row(row), **metrics, "status": status, "error": error, "attempts": 1,
            "wall_s": time.perf_counter() - t0, "worker": worker_name(),
            "finished_at": time.time()}
