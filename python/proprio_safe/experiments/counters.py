"""The controller status's event counters that the estimation experiments report: the sensor
faults the estimator detected and what the controller did about bad states."""

from __future__ import annotations

from typing import Any

#: Counters reported when the status has them (``Controller.status().to_dict()`` keys).
STATUS_COUNTERS = ("stale_imu_samples", "qp_relaxed_count", "mpc_failures",
                   "torque_saturations", "trunk_below_plane_ticks", "foothold_fallbacks",
                   "ground_misses", "footholds_off_drops", "mpc_fallback_count",
                   "plane_misfit_ticks")
#: Name fragments of further fault counters (added by the estimator's fault handling).
FAULT_COUNTER_WORDS = ("stale", "lost", "offset", "repeated")


def status_counters(status: Any) -> dict[str, int]:
    """The counters of ``status`` (a ``Controller.status()``) named in :data:`STATUS_COUNTERS`
    or holding one of :data:`FAULT_COUNTER_WORDS`, as ints, in that order."""
    d = status.to_dict()
    keys = [k for k in STATUS_COUNTERS if k in d]
    keys += [k for k, v in d.items() if k not in keys and isinstance(v, int)
             and not isinstance(v, bool) and any(w in k for w in FAULT_COUNTER_WORDS)]
    return {k: int(d[k]) for k in keys}
