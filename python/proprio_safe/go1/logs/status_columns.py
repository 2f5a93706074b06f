"""The controller status -> the status columns of the runner log: the one place where the
runner reads the controller's status.

The columns are those of :data:`~proprio_safe.go1.logs.records.STATUS_FIELDS` and
:data:`~proprio_safe.go1.logs.records.OPTIONAL_STATUS_FIELDS` in a
:data:`~proprio_safe.go1.logs.records.RUNNER_RECORD` buffer. The status is read once per
logged WALK tick; the estimate block (position, velocity, rpy, plane) is written as one run of
float32 columns.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from .columns import field_block
from .records import RUNNER_RECORD, fill_status


class StatusSource(Protocol):
    """What is read here: :meth:`proprio_safe.controller.Controller.status`."""

    def status(self) -> Any: ...


class StatusColumns:
    """Writes the controller status into the status columns of one record buffer.

    Args:
        buffer: one :data:`RUNNER_RECORD` record (``RUNNER_RECORD.itemsize`` bytes).

    Attributes:
        missing: logged status keys the controller did not report (their columns are NaN).
    """

    def __init__(self, buffer: bytearray) -> None:
        self._row = np.frombuffer(buffer, RUNNER_RECORD)[0]  # writes go to ``buffer``
        # est_position, est_velocity, est_rpy, plane_normal (3 each), plane_d
        self._est = field_block(buffer, RUNNER_RECORD, "est_position", "plane_d")
        self._flags = field_block(buffer, RUNNER_RECORD, "contacts", "scheduled_swing")
        probs = field_block(buffer, RUNNER_RECORD, "contact_prob", "forces")
        self._prob, self._forces = probs[:4], probs[4:].reshape(4, 3)
        self._times = field_block(buffer, RUNNER_RECORD, "last_solve_time_s",
                                  "mpc_solution_age_s")
        self._solves = field_block(buffer, RUNNER_RECORD, "mpc_solves", "mpc_solves")
        self.missing: set[str] = set()

    def read(self, controller: StatusSource) -> None:
        """Reads the controller's status of its last tick into the columns."""
        st = controller.status()
        try:
            e = self._est
            e[0:3] = st["base_position"]
            e[3:6] = st["base_velocity"]
            e[6:9] = st["rpy"]
            e[9:12] = st["plane_normal"]
            e[12] = st["plane_d"]
            f = self._flags
            f[0:4] = st["contacts"]
            f[4:8] = st["scheduled_swing"]
            self._prob[:] = st["contact_prob"]
            self._forces[...] = st["forces"]
            self._solves[0] = st["mpc_solves"]
            age = st.get("mpc_solution_age_s")
            self._times[0] = st["last_solve_time_s"]
            self._times[1] = math.nan if age is None else age
        except (KeyError, TypeError, ValueError):  # a key missing or mis-shaped: key by key
            self.clear()
            fill_status(self._row, st, self.missing)

    def clear(self) -> None:
        """No status this tick: NaN floats, zero flags and counters."""
        self._est[:] = np.nan
        self._flags[:] = 0
        self._prob[:] = np.nan
        self._forces[...] = np.nan
        self._times[:] = np.nan
        self._solves[0] = 0
