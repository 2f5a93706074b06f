"""The paper's Sec. V values next to which each acceptance check is reported.

Keys are the check keys of each experiment's ``acceptance`` dict. A value is the paper's
number or statement as printed; where Sec. V gives none, :class:`PaperValue` holds "n/a" and
the reason. The acceptance bounds themselves are the experiments' (not restated here).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperValue:
    """What the paper reports for one check: ``text`` (its value, or ``"n/a"``) and ``note``
    (where it is reported, or why there is no value)."""

    text: str
    note: str = ""

    @property
    def available(self) -> bool:
        return self.text != "n/a"


def _na(reason: str) -> PaperValue:
    return PaperValue("n/a", reason)


_FIG_ONLY_CLIFF = "Sec. V-D describes this run qualitatively (figure and video), no number"

#: Experiment -> (section of the paper, title).
SECTIONS = {
    "terrain": ("Sec. V-A", "Terrain estimation: maps and support planes"),
    "contact": ("Sec. V-B", "Contact estimation with pseudo-contacts"),
    "state": ("Sec. V-C", "State estimation: trunk height, coupled vs decoupled"),
    "cliff": ("Sec. V-D", "Global safety: the cliff with and without CBFs, then turn left"),
    "local": ("Sec. IV-B", "Local safety: attitude commanded off the slope"),
}

#: Experiment -> check key -> the paper's value.
PAPER: dict[str, dict[str, PaperValue]] = {
    "terrain": {
        "plane_error_slope1_deg": PaperValue("0.1399 deg", "proposed method, first slope"),
        "plane_error_slope2_deg": PaperValue("0.3320 deg", "proposed method, second slope"),
        "platform_height_error_cm": PaperValue(
            "-0.1987 cm", "signed; the check bounds its magnitude"),
        "between_tracks_mae_cm": _na(
            "the paper shows the point-updating trench between the foot tracks in a figure, "
            "without a number"),
        "map_rmse_m": _na("the paper reports no map height error"),
    },
    "contact": {
        "terrain_informed_stance_recall": _na(
            "Sec. V-B compares the two contact decisions in a figure, without a number"),
    },
    "state": {
        "mae_reduction_pct": PaperValue("64.8 %", "ten runs, vertical motion"),
        "variance_reduction_pct": PaperValue(
            "47.2 %", "\"error variance across experiments\"; ours is the pooled variance"),
    },
    "cliff": {
        "without_cbf_fell_over_front_edge": PaperValue(
            "yes", "\"entered the hazardous region and finally tipped over\""),
        "without_cbf_min_margin_front_m": _na(_FIG_ONLY_CLIFF),
        "with_cbf_fell": PaperValue("no", "\"prevented tipping over\""),
        "approach_hazard_fraction": PaperValue(
            "found", "\"detected the hazardous points\"; no fraction given"),
        "approach_min_margin_m": _na(_FIG_ONLY_CLIFF),
        "approach_min_foot_margin_front_m": _na(_FIG_ONLY_CLIFF),
        "approach_final_speed_mps": PaperValue(
            "stopped", "\"executes a stop-approaching maneuver\"; no speed given"),
        "left_progress_m": PaperValue(
            "moved again", "\"the robot could move again until it reached the left hazardous "
            "boundary\""),
        "left_min_margin_m": _na(_FIG_ONLY_CLIFF),
        "left_min_foot_margin_m": _na(_FIG_ONLY_CLIFF),
        "left_final_margin_left_m": PaperValue(
            "at the left boundary", "no distance given"),
        "left_final_speed_mps": PaperValue("stopped", "no speed given"),
    },
}

#: The local CBF has no experiment in Sec. V: every check of it is "n/a" for this reason.
LOCAL_REASON = "no local-CBF run in Sec. V (the bound follows Table I's slope tolerance delta)"

#: Rows of the terrain comparison: the local-slope baseline's plane errors in the paper.
TERRAIN_BASELINE = {
    "plane_error_slope1_deg": PaperValue("0.1490 deg", "local slope approximation"),
    "plane_error_slope2_deg": PaperValue("0.2271 deg", "local slope approximation"),
    "platform_height_error_cm": PaperValue("-0.1775 cm", "local slope approximation, signed"),
}


def paper_value(experiment: str, key: str) -> PaperValue:
    """The paper's value of check ``key`` of ``experiment`` ("n/a" with a reason when the
    paper has none or the key is unknown to this table)."""
    if experiment == "local":
        return _na(LOCAL_REASON)
    value = PAPER.get(experiment, {}).get(key)
    return value if value is not None else _na("not reported in the paper")
