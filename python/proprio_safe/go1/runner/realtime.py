"""Real-time setup of a loop thread: SCHED_FIFO priority and CPU pinning, undone afterwards.

Linux applies ``sched_setscheduler(0, ...)`` and ``sched_setaffinity(0, ...)`` to the calling
thread only, so threads started before (the controller's MPC solver, the log writer) keep the
normal scheduler and every CPU; threads started while the settings hold inherit them, which is
why :class:`RealtimeSettings` restores the previous ones on :meth:`RealtimeSettings.restore`.

When the OS refuses, :class:`RealtimeSetupError` names the option, the value and what to do.
"""

from __future__ import annotations

import os
from typing import Optional

from ...errors import ProprioSafeError


class RealtimeSetupError(ProprioSafeError, RuntimeError):
    """The OS refused a real-time setting; the message names the option and the fix."""


_PRIVILEGE_HINT = (
    "run as root, give the Python binary CAP_SYS_NICE (sudo setcap cap_sys_nice+ep "
    "<python>), or allow real-time priorities to the user (rtprio in "
    "/etc/security/limits.conf, ulimit -r)"
)


class RealtimeSettings:
    """SCHED_FIFO and CPU affinity of the calling thread, applied by :meth:`apply`.

    Args:
        rt_priority: SCHED_FIFO priority 1..99, or 0 to keep the scheduler.
        cpu: the CPU to pin to, or -1 to keep the affinity.
    """

    def __init__(self, rt_priority: int = 0, cpu: int = -1) -> None:
        self.rt_priority = int(rt_priority)
        self.cpu = int(cpu)
        self._previous_policy: Optional[tuple[int, int]] = None
        self._previous_cpus: Optional[set[int]] = None

    def apply(self) -> None:
        """Pins and raises the calling thread; RealtimeSetupError (nothing changed) when the
        OS refuses either."""
        if self.cpu >= 0:
            try:
                previous = os.sched_getaffinity(0)
                os.sched_setaffinity(0, {self.cpu})
            except (OSError, ValueError) as exc:
                raise RealtimeSetupError(
                    f"--cpu {self.cpu} (runner.cpu): the OS refused to pin the loop to CPU "
                    f"{self.cpu} ({exc}); pick one of the CPUs this process may use, "
                    f"{sorted(os.sched_getaffinity(0))}, or -1 for no pinning"
                ) from exc
            self._previous_cpus = previous
        if self.rt_priority > 0:
            try:
                policy = os.sched_getscheduler(0)
                priority = os.sched_getparam(0).sched_priority
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.rt_priority))
            except PermissionError as exc:
                self._undo_affinity()
                raise RealtimeSetupError(
                    f"--rt-priority {self.rt_priority} (runner.rt_priority): the OS refused "
                    f"SCHED_FIFO priority {self.rt_priority} ({exc}); {_PRIVILEGE_HINT}; or "
                    "run without --rt-priority (0)"
                ) from exc
            except (OSError, ValueError) as exc:
                self._undo_affinity()
                lo = os.sched_get_priority_min(os.SCHED_FIFO)
                hi = os.sched_get_priority_max(os.SCHED_FIFO)
                raise RealtimeSetupError(
                    f"--rt-priority {self.rt_priority} (runner.rt_priority): SCHED_FIFO "
                    f"failed ({exc}); expected a priority in [{lo}, {hi}], or 0 to keep the "
                    "normal scheduler"
                ) from exc
            self._previous_policy = (policy, priority)

    def _undo_affinity(self) -> None:
        if self._previous_cpus is not None:
            os.sched_setaffinity(0, self._previous_cpus)
            self._previous_cpus = None

    def restore(self) -> None:
        """Puts back the scheduler and affinity :meth:`apply` changed (idempotent)."""
        if self._previous_policy is not None:
            policy, priority = self._previous_policy
            os.sched_setscheduler(0, policy, os.sched_param(priority))
            self._previous_policy = None
        self._undo_affinity()
