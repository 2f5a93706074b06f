"""What an onboard run reports: :class:`RunResult` (exit reason, ticks per state, link
counters, safety trips, loop timing)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Optional

from ..link.connection import LinkCounters
from ..link.rate import TimingSummary


@dataclass
class RunResult:
    """How a run went.

    Attributes:
        exit_reason: why the loop ended ("time limit" (seconds or max_ticks), "remote stop (B)",
            "interrupted (Ctrl-C)", "controller error: ...", "safety: ...", "exception: ...").
        damping_reason: why the last DAMPING state was entered, or None.
        ticks: loop ticks run (without the shutdown ticks).
        ticks_per_state: ticks spent in each state (shutdown ticks included in DAMPING).
        timing: loop timing of the run (:class:`~proprio_safe.go1.link.rate.TimingSummary`).
        counters: the link counters at the end.
        safety_trips: failures per safety check.
        safety_message: the last safety failure's message, or None.
        controller_error: the controller exception's message, or None.
        remote_errors: rejected remote readings.
        dry_run: whether only damping was sent.
        log_path, log_records, log_dropped: the log file and its record counts (None, 0, 0
            without a log).
        status_keys_missing: Controller.status() keys the log wanted but did not get.
    """

    exit_reason: str
    damping_reason: Optional[str]
    ticks: int
    ticks_per_state: dict[str, int]
    timing: TimingSummary
    counters: LinkCounters
    safety_trips: dict[str, int]
    safety_message: Optional[str]
    controller_error: Optional[str]
    remote_errors: int
    dry_run: bool
    log_path: Optional[str] = None
    log_records: int = 0
    log_dropped: int = 0
    status_keys_missing: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (for JSON)."""
        d = dataclasses.asdict(self)
        d["timing"] = self.timing.as_dict()
        return d

    def report(self) -> str:
        """Text summary: exit reason, ticks per state, link counters and the timing table."""
        c = self.counters
        lines = [
            f"exit: {self.exit_reason}" + (" (dry run)" if self.dry_run else ""),
            "ticks per state: " + ", ".join(f"{k} {v}" for k, v in self.ticks_per_state.items()),
            f"link: sent {c.sent}, received {c.received}, accepted {c.accepted}, "
            f"crc {c.crc_errors}, length {c.bad_length}, head {c.bad_head}, value "
            f"{c.bad_value}, stale {c.stale}, duplicated {c.duplicated}, lost {c.lost}",
            "safety trips: " + ", ".join(f"{k} {v}" for k, v in self.safety_trips.items()),
            self.timing.table(),
        ]
        if self.log_path:
            lines.append(f"log: {self.log_path} ({self.log_records} records, "
                         f"{self.log_dropped} dropped)")
        return "\n".join(lines)
