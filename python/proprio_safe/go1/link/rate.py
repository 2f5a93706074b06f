"""A fixed-rate loop clock on ``time.perf_counter`` and the timing statistics of a loop.

:class:`FixedRateClock` keeps an absolute schedule ``t0 + k * period``: a late tick never shifts
the following ones, so the mean rate stays exact. It waits with ``time.sleep`` until a short
moment before the deadline and then spins (``spin_s``), because a plain sleep overshoots by the
kernel's timer slack. A tick that starts more than one period late skips the deadlines it missed
(counted in ``missed``) instead of running a burst of catch-up ticks with stale data.

:class:`LoopTiming` records, per tick, the actual start time, its lateness against the schedule
(the jitter) and the work time, in preallocated arrays, and summarises them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

#: Default spin before each deadline, s (covers the usual 50 us timer slack plus wake-up).
DEFAULT_SPIN_S = 0.0002


class FixedRateClock:
    """Absolute-schedule clock.

    Args:
        period_s: loop period, s (> 0).
        spin_s: busy-wait before each deadline, s (>= 0, < period).

    Attributes:
        period: the period, s.
        missed: deadlines skipped because a tick started more than one period late.
    """

    def __init__(self, period_s: float, spin_s: float = DEFAULT_SPIN_S) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f"period_s: {period_s!r} (expected a finite period > 0 in s)")
        if not (math.isfinite(spin_s) and 0.0 <= spin_s < period_s):
            raise ValueError(f"spin_s: {spin_s!r} (expected 0 <= spin_s < period_s = {period_s})")
        self.period = float(period_s)
        self._spin = float(spin_s)
        self._next: float | None = None
        self.missed = 0

    def start(self) -> float:
        """Starts the schedule now; returns the first deadline (now)."""
        self._next = time.perf_counter()
        self.missed = 0
        return self._next

    @property
    def deadline(self) -> float:
        """The scheduled start of the next tick (perf_counter seconds)."""
        if self._next is None:
            raise RuntimeError("FixedRateClock: start() was not called")
        return self._next

    def wait(self) -> tuple[float, float]:
        """Waits for the next deadline; returns (scheduled start, actual start) and advances the
        schedule by one period (or more, if the tick is more than one period late)."""
        scheduled = self.deadline
        remaining = scheduled - time.perf_counter()
        if remaining > self._spin:
            time.sleep(remaining - self._spin)
        now = time.perf_counter()
        while now < scheduled:
            now = time.perf_counter()
        late = now - scheduled
        skip = int(late // self.period)  # whole periods missed: their deadlines are dropped
        self.missed += skip
        self._next = scheduled + (skip + 1) * self.period
        return scheduled + skip * self.period, now


def _percentiles(values: np.ndarray) -> dict[str, float]:
    if values.size == 0:
        return {"p50": math.nan, "p99": math.nan, "max": math.nan, "mean": math.nan}
    p50, p99 = np.percentile(values, (50.0, 99.0))
    return {
        "p50": float(p50),
        "p99": float(p99),
        "max": float(values.max()),
        "mean": float(values.mean()),
    }


@dataclass
class TimingSummary:
    """Loop timing over the recorded ticks, in milliseconds.

    Attributes:
        ticks: ticks recorded (the statistics cover the last ``capacity`` of them).
        period_ms: p50/p99/max/mean of the interval between consecutive tick starts.
        jitter_ms: p50/p99/max/mean of the lateness of each tick start against its schedule.
        work_ms: p50/p99/max/mean of the time from tick start to the end of its work.
        overruns: ticks whose work ended after the next tick's deadline.
        missed: deadlines skipped by the clock.
        nominal_period_ms: the configured period.
    """

    ticks: int
    period_ms: dict[str, float]
    jitter_ms: dict[str, float]
    work_ms: dict[str, float]
    overruns: int
    missed: int
    nominal_period_ms: float

    def as_dict(self) -> dict[str, object]:
        """Plain dict (for JSON)."""
        return {
            "ticks": self.ticks,
            "period_ms": dict(self.period_ms),
            "jitter_ms": dict(self.jitter_ms),
            "work_ms": dict(self.work_ms),
            "overruns": self.overruns,
            "missed": self.missed,
            "nominal_period_ms": self.nominal_period_ms,
        }

    def table(self) -> str:
        """A small text table."""
        lines = [
            f"loop timing over {self.ticks} ticks (nominal period {self.nominal_period_ms:.3f} ms)",
            f"{'':10s} {'p50':>9s} {'p99':>9s} {'max':>9s}",
        ]
        for name, stats in (
            ("period", self.period_ms),
            ("jitter", self.jitter_ms),
            ("work", self.work_ms),
        ):
            lines.append(
                f"{name + ' ms':10s} {stats['p50']:9.4f} {stats['p99']:9.4f} {stats['max']:9.4f}"
            )
        lines.append(f"overruns {self.overruns}, missed deadlines {self.missed}")
        return "\n".join(lines)


class LoopTiming:
    """Per-tick timing records in preallocated ring arrays.

    Args:
        period_s: the nominal period, s.
        capacity: ticks kept (older ones are overwritten; counters cover all ticks).
    """

    def __init__(self, period_s: float, capacity: int = 1 << 18) -> None:
        if capacity < 2:
            raise ValueError(f"capacity: {capacity!r} (expected >= 2 ticks)")
        self._period = float(period_s)
        self._capacity = int(capacity)
        self._start = np.zeros(self._capacity)
        self._late = np.zeros(self._capacity)
        self._work = np.zeros(self._capacity)
        self.ticks = 0
        self.overruns = 0

    def record(self, scheduled: float, start: float, end: float) -> None:
        """Records one tick: its scheduled and actual start and the end of its work (s)."""
        i = self.ticks % self._capacity
        self._start[i] = start
        self._late[i] = start - scheduled
        self._work[i] = end - start
        if end > scheduled + self._period:
            self.overruns += 1
        self.ticks += 1

    def _ordered(self, arr: np.ndarray) -> np.ndarray:
        n = min(self.ticks, self._capacity)
        if self.ticks <= self._capacity:
            return arr[:n]
        i = self.ticks % self._capacity
        return np.concatenate([arr[i:], arr[:i]])

    def summary(self, missed: int = 0) -> TimingSummary:
        """Statistics of the recorded ticks (``missed`` from the clock)."""
        starts = self._ordered(self._start)
        return TimingSummary(
            ticks=self.ticks,
            period_ms=_percentiles(1e3 * np.diff(starts)),
            jitter_ms=_percentiles(1e3 * self._ordered(self._late)),
            work_ms=_percentiles(1e3 * self._ordered(self._work)),
            overruns=self.overruns,
            missed=int(missed),
            nominal_period_ms=1e3 * self._period,
        )
