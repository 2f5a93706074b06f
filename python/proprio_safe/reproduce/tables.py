"""Results of the experiments as report tables: metric, the paper's value, ours, the acceptance
bound and pass/fail (pure functions of the results dicts).

The paper's values are those of its Sec. V (simulation in Gazebo): support plane errors
0.1399 deg / 0.3320 deg on the two slopes and -0.1987 cm on the platform (fusion), a smooth map
without the point-update baseline's trench between the tracks, contact kept through
pseudo-contacts, a 64.8 % lower height MAE and 47.2 % lower variance with terrain coupling, and a
robot that stops at the cliff's edges with CBFs and falls without them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional

#: Safety bounds: the trunk origin stays this far inside the edges, m; stopped below this, m/s.
MIN_EDGE_MARGIN_M = 0.05
STOPPED_MPS = 0.15


@dataclass(frozen=True)
class Row:
    """One table row: ``paper`` and ``bound`` are text (the paper's claims are partly
    qualitative), ``ours`` the measured number (None when it could not be measured)."""

    metric: str
    paper: str
    ours: Optional[float]
    bound: str
    passed: bool
    unit: str = ""


def _acc_row(acc: Mapping[str, Any], key: str, metric: str, paper: str, op: str,
             unit: str) -> Row:
    a = acc.get(key)
    if a is None:
        return Row(metric, paper, None, f"{op} ?", False, unit)
    v = a["value"]
    return Row(metric, paper, v if v is not None and math.isfinite(v) else None,
               f"{op} {a['target']:g}", bool(a["passed"]), unit)


def terrain_rows(r: Mapping[str, Any]) -> list[Row]:
    """Sec. V-A: support plane and map on paper_slopes (fusion at 0.05 m)."""
    acc = r.get("acceptance", {})
    return [
        _acc_row(acc, "plane_error_slope1_deg", "plane angle error, slope 1", "0.1399", "<=",
                 "deg"),
        _acc_row(acc, "plane_error_slope2_deg", "plane angle error, slope 2", "0.3320", "<=",
                 "deg"),
        _acc_row(acc, "platform_height_error_cm", "platform plane height error, absolute",
                 "-0.1987", "<=", "cm"),
        _acc_row(acc, "between_tracks_mae_cm", "map MAE between the tracks",
                 "smooth (no trench)", "<=", "cm"),
        _acc_row(acc, "map_rmse_m", "map RMSE along the path", "-", "<=", "m"),
    ]


def contact_rows(r: Mapping[str, Any]) -> list[Row]:
    """Sec. V-B: contact through pseudo-contacts."""
    return [_acc_row(r.get("acceptance", {}), "terrain_informed_stance_recall",
                     "stance recall with terrain information", "covers pseudo-contacts", ">=",
                     "")]


def state_rows(r: Mapping[str, Any]) -> list[Row]:
    """Sec. V-C: trunk height, coupled vs decoupled."""
    acc = r.get("acceptance", {})
    return [
        _acc_row(acc, "mae_reduction_pct", "height MAE reduction", "64.8", ">=", "%"),
        _acc_row(acc, "variance_reduction_pct", "height error variance reduction", "47.2", ">=",
                 "%"),
    ]


def safety_rows(with_cbf: Mapping[str, Any], without_cbf: Mapping[str, Any]) -> list[Row]:
    """Sec. V-D: the cliff with and without CBFs, and the turn left."""
    app = with_cbf["cliff"]["approach"]
    left = with_cbf["cliff"]["left"]

    def num(v: Any) -> Optional[float]:
        return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None

    m_app, m_left = num(app.get("min_margin_to_edge_m")), num(left.get("min_margin_to_edge_m"))
    s_app, s_left = num(app.get("final_speed_mps")), num(left.get("final_speed_mps"))
    return [
        Row("without CBFs: fell", "tipped over", float(bool(without_cbf["fell"])), "= 1",
            bool(without_cbf["fell"])),
        Row("with CBFs: fell", "no fall", float(bool(with_cbf["fell"])), "= 0",
            not with_cbf["fell"]),
        Row("with CBFs: min margin to the front edge", "stops before it", m_app,
            f">= {MIN_EDGE_MARGIN_M:g}", m_app is not None and m_app >= MIN_EDGE_MARGIN_M, "m"),
        Row("with CBFs: speed at the end of the approach", "stopped", s_app,
            f"< {STOPPED_MPS:g}", s_app is not None and s_app < STOPPED_MPS, "m/s"),
        Row("turned left: min margin to the edges", "moves to the left edge", m_left,
            f">= {MIN_EDGE_MARGIN_M:g}", m_left is not None and m_left >= MIN_EDGE_MARGIN_M, "m"),
        Row("turned left: final speed", "stops at it", s_left, f"< {STOPPED_MPS:g}",
            s_left is not None and s_left < STOPPED_MPS, "m/s"),
    ]
