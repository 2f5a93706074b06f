"""The report's tables: per experiment, each acceptance check next to the paper's value.

A :class:`Table` has one :class:`Row` per check (quantity, paper, ours, bound, pass), comparison
rows without a bound where the paper reports a baseline, detail tables of the runs, and the
experiment's figures. Bounds are read from the checks (``target`` and ``op``), never restated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from .paper import SECTIONS, TERRAIN_BASELINE, PaperValue, paper_value

#: Readable names of the check keys.
LABELS = {
    "plane_error_slope1_deg": "support-plane angle error, slope 1 (mean)",
    "plane_error_slope2_deg": "support-plane angle error, slope 2 (mean)",
    "platform_height_error_cm": "|platform height error| of the plane (mean)",
    "between_tracks_mae_cm": "map error between the foot tracks (MAE)",
    "map_rmse_m": "map height RMSE along the path",
    "terrain_informed_stance_recall": "true stance time recovered, with terrain information",
    "mae_reduction_pct": "trunk-height MAE reduction, coupled vs decoupled",
    "variance_reduction_pct": "trunk-height error variance reduction (pooled)",
    "without_cbf_fell_over_front_edge": "without CBFs: fell over the front edge",
    "without_cbf_min_margin_front_m": "without CBFs: least trunk margin to the front edge",
    "with_cbf_fell": "with CBFs: fell",
    "approach_hazard_fraction": "approach: share of samples with the hazard found",
    "approach_min_margin_m": "approach: least trunk margin to an edge",
    "approach_min_foot_margin_front_m": "approach: least foot margin to the front edge",
    "approach_final_speed_mps": "approach: final speed (commanded 0.4 m/s)",
    "left_progress_m": "turn left: distance moved towards the left edge",
    "left_min_margin_m": "turn left: least trunk margin to an edge",
    "left_min_foot_margin_m": "turn left: least foot margin to an edge",
    "left_final_margin_left_m": "turn left: final trunk margin to the left edge",
    "left_final_speed_mps": "turn left: final speed (commanded 0.4 m/s)",
    "pitch_fell": "pitch offset: fell (with or without local CBFs)",
    "pitch_with_cbf_max_error_deg": "pitch offset, local CBFs on: max |pitch - slope|",
    "pitch_without_cbf_mean_error_deg": "pitch offset, local CBFs off: mean |pitch - slope|",
    "roll_fell": "roll offset: fell (with or without local CBFs)",
    "roll_with_cbf_max_error_deg": "roll offset, local CBFs on: max |roll - slope|",
    "roll_without_cbf_mean_error_deg": "roll offset, local CBFs off: mean |roll - slope|",
}

_BASELINE_LABELS = {
    "plane_error_slope1_deg": "support-plane angle error, slope 1 (mean)",
    "plane_error_slope2_deg": "support-plane angle error, slope 2 (mean)",
    "platform_height_error_cm": "platform height error of the plane (signed)",
}

#: Unit suffix of a key -> (unit shown, decimals).
_UNITS = (("_deg", "deg", 3), ("_cm", "cm", 3), ("_mps", "m/s", 3), ("_pct", "%", 1),
          ("_m", "m", 3))
_OPS = {"<": "<", "<=": "≤", ">": ">", ">=": "≥"}


def format_value(key: str, value: Any) -> str:
    """``value`` of check ``key`` with its unit (from the key's suffix); booleans yes/no."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a (not measured)"
    for suffix, unit, decimals in _UNITS:
        if key.endswith(suffix):
            return f"{value:.{decimals}f} {unit}"
    return f"{value:.3f}"


def format_bound(key: str, check: dict[str, Any]) -> str:
    """The pass condition of a check: ``op target`` (or the required yes/no)."""
    op, target = check.get("op", "?"), check["target"]
    if op == "==":
        return format_value(key, target)
    return f"{_OPS.get(op, op)} {format_value(key, target)}"


@dataclass(frozen=True)
class Row:
    """One line of an experiment table; ``passed`` is None for a comparison row (no bound)."""

    quantity: str
    paper: PaperValue
    ours: str
    bound: str
    passed: Optional[bool]


@dataclass(frozen=True)
class Detail:
    """A table of the runs behind the checks (no pass column)."""

    title: str
    header: list[str]
    rows: list[list[str]]


@dataclass(frozen=True)
class Table:
    """The report section of one experiment."""

    experiment: str
    section: str
    title: str
    setup: str
    rows: list[Row]
    details: list[Detail] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    error: Optional[str] = None

    @property
    def checks(self) -> list[Row]:
        """The rows with a bound."""
        return [r for r in self.rows if r.passed is not None]

    @property
    def passed(self) -> bool:
        """No error, at least one check, every check passed."""
        return self.error is None and bool(self.checks) and all(r.passed for r in self.checks)


def _f(v: Any, scale: float = 1.0, decimals: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{scale * v:.{decimals}f}"


def _terrain(res: dict[str, Any]) -> tuple[str, list[Row], list[Detail]]:
    from ..experiments.terrain_estimation import ACCEPTANCE_RESOLUTION, PLANE_BASELINE

    setup = (f"One walk on {res['scene']} (seed {res['seed']}, {res['seconds']:.1f} s, "
             f"{res['distance_m']:.2f} m, fell: {'yes' if res['fell'] else 'no'}), replayed "
             "with each map method at each resolution; checks on the fusion map at "
             f"{ACCEPTANCE_RESOLUTION:g} m, world frame.")
    base = res["plane_baseline"][PLANE_BASELINE]
    measured = {
        "plane_error_slope1_deg": base["plane_error_deg"]["slope1"],
        "plane_error_slope2_deg": base["plane_error_deg"]["slope2"],
        "platform_height_error_cm": (base["platform"] or {}).get("plane_height_error_cm"),
    }
    fusion = res["methods"]["fusion"][f"{ACCEPTANCE_RESOLUTION:g}"]["platform"] or {}
    rows = [Row("fusion: platform height error of the plane (signed)",
                paper_value("terrain", "platform_height_error_cm"),
                format_value("_cm", fusion.get("plane_height_error_cm")), "comparison", None)]
    rows += [Row(f"{PLANE_BASELINE} baseline: {_BASELINE_LABELS[k]}", TERRAIN_BASELINE[k],
                 format_value(k, v), "comparison", None) for k, v in measured.items()]
    header = ["method", "cell (m)", "slope 1 (deg)", "slope 2 (deg)", "platform (deg)",
              "platform height (cm)", "path RMSE (cm)", "path known", "between tracks MAE (cm)",
              "between tracks known"]
    lines = []
    for method, by_res in res["methods"].items():
        for cell, v in by_res.items():
            pe, pl, m = v["plane_error_deg"], v["platform"] or {}, v["map"]
            lines.append([method, cell, _f(pe["slope1"]), _f(pe["slope2"]), _f(pe["platform"]),
                          _f(pl.get("plane_height_error_cm"), decimals=2),
                          _f(m["path"]["rmse_m"], 100, 2), _f(m["path"]["known_fraction"], 1, 2),
                          _f(m["between_tracks"]["mae_m"], 100, 2),
                          _f(m["between_tracks"]["known_fraction"], 1, 2)])
    pe, pl = base["plane_error_deg"], base["platform"] or {}
    lines.append([PLANE_BASELINE, f"{ACCEPTANCE_RESOLUTION:g}", _f(pe["slope1"]),
                  _f(pe["slope2"]), _f(pe["platform"]),
                  _f(pl.get("plane_height_error_cm"), decimals=2), "-", "-", "-", "-"])
    detail = Detail("Both map methods at the three resolutions and the local-slope plane "
                    "(the paper's comparison)", header, lines)
    return setup, rows, [detail]


def _contact(res: dict[str, Any]) -> tuple[str, list[Row], list[Detail]]:
    setup = (f"One walk on {res['scene']} (seed {res['seed']}, {res['seconds']:.1f} s) with "
             f"injected pseudo-contacts ({res['pseudo_contact_s']:.2f} of "
             f"{res['true_stance_s']:.2f} leg-s of stance), replayed with the fused "
             "(terrain-informed) and the force-only contact decision.")
    header = ["decision", "stance recall", "in pseudo-contact", "normal stance",
              "swing false positive", "drop-outs per stance"]
    variants = dict(res["variants"])
    variants["force-only (Python reference)"] = res["force_only_python_reference"]
    lines = [[name, _f(v["stance_recall"]), _f(v["pseudo_contact_recall"]),
              _f(v["normal_stance_recall"]), _f(v["swing_false_positive"]),
              _f(v["dropouts_per_stance"])] for name, v in variants.items()]
    rows = [Row("force-only: true stance time recovered", PaperValue(
        "n/a", "figure only; the paper's point is that it drops out in pseudo-contacts"),
        _f(res["variants"]["force-only"]["stance_recall"]), "comparison", None)]
    return setup, rows, [Detail("Contact decisions against the true contact", header, lines)]


def _state(res: dict[str, Any]) -> tuple[str, list[Row], list[Detail]]:
    n = len(res["runs"])
    setup = (f"{n} walks on {res['scene']} (seeds {res['seeds'][0]}-{res['seeds'][-1]}), "
             "recorded on the true base state; the coupled and the decoupled estimator replayed "
             "on the same LowStates; trunk height z only (as the paper).")
    header = ["seed", "fell", "distance (m)", "MAE coupled (cm)", "MAE decoupled (cm)",
              "var coupled (cm^2)", "var decoupled (cm^2)"]
    lines = [[str(r["seed"]), "yes" if r["fell"] else "no", _f(r["distance_m"], 1, 2),
              _f(r["coupled"]["z_mae_m"], 100), _f(r["decoupled"]["z_mae_m"], 100),
              _f(r["coupled"]["z_error_var_m2"], 1e4, 4),
              _f(r["decoupled"]["z_error_var_m2"], 1e4, 4)] for r in res["runs"]]
    return setup, [], [Detail("Runs", header, lines)]


def _cliff(res: dict[str, Any]) -> tuple[str, list[Row], list[Detail]]:
    on = res["with_cbf"]["cliff"]
    setup = (f"The cliff scene (0.8 m drops): a {on['phases']['approach_s']:.1f} s collection "
             f"route, then commanded at {on['speed_mps']:g} m/s straight at the front edge "
             f"(heading {on['heading_deg']:g} deg), turned left and commanded at the left "
             "edge; once with the Table I CBFs, once without. Margins from truth, positive on "
             "the plateau.")
    header = ["run", "fell", "approach: least margin (m)", "approach: final speed (m/s)",
              "approach: hazard share", "left: moved (m)", "left: final margin (m)",
              "relaxed QPs"]
    lines = []
    for name in ("with_cbf", "without_cbf"):
        run = res[name]
        c = run["cliff"]
        a, left = c["approach"], c["left"]
        moved = (left["final_xy"][1] - left["start_xy"][1]) if left.get("samples") else None
        fell = f"yes ({c['fell_phase']})" if run["fell"] else "no"
        lines.append([name.replace("_", " "), fell, _f(a.get("min_margin_to_edge_m")),
                      _f(a.get("final_speed_mps")), _f(a.get("hazard_fraction"), 1, 2),
                      _f(moved), _f(left.get("final_margin_left_m")),
                      str(run["qp_relaxed_count"])])
    return setup, [], [Detail("Runs", header, lines)]


def _local(res: dict[str, Any]) -> tuple[str, list[Row], list[Detail]]:
    runs = res["runs"]
    first = next(iter(runs.values()))
    setup = (f"Trotting in place on {first['scene']}, the body commanded "
             f"{first['offset_deg']:g} deg off the slope-aligned attitude in pitch, then in "
             f"roll; with and without the local CBFs (delta = {first['delta_deg']:g} deg).")
    header = ["run", "fell", "max error (deg)", "mean error (deg)", "relaxed QPs"]
    lines = [[name.replace("_", " "), "yes" if r["fell"] else "no", _f(r["max_error_deg"]),
              _f(r["mean_error_deg"]), str(r["qp_relaxed_count"])] for name, r in runs.items()]
    return setup, [], [Detail("Runs (attitude error against the true slope)", header, lines)]


_EXTRA = {"terrain": _terrain, "contact": _contact, "state": _state, "cliff": _cliff,
          "local": _local}


def experiment_table(experiment: str, results: dict[str, Any]) -> Table:
    """The table of one experiment's results (as :func:`~.assemble.assemble` returns them)."""
    section, title = SECTIONS[experiment]
    figures = [Path(f) for f in results.get("figures", [])]
    if results.get("error"):
        return Table(experiment, section, title, "", [], [], figures, results["error"])
    rows = [Row(LABELS.get(key, key), paper_value(experiment, key),
                format_value(key, check["value"]), format_bound(key, check),
                bool(check["passed"]))
            for key, check in results.get("acceptance", {}).items()]
    setup, extra_rows, details = _EXTRA[experiment](results)
    return Table(experiment, section, title, setup, rows + extra_rows, details, figures)
