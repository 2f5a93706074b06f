"""The controller status -> the status columns of the runner log: the one place where the
runner reads the controller's status.

The columns are those of :data:`~proprio_safe.go1.logs.records.STATUS_FIELDS` and
:data:`~proprio_safe.go1.logs.records.OPTIONAL_STATUS_FIELDS` in a
:data:`~proprio_safe.go1.logs.records.RUNNER_RECORD` buffer. The status is read once per
logged WALK tick; the estimate block (position, velocity, rpy, plane) is written as one run of
float32 columns. The fault counters are read every tick; the foot-force offsets and gains,
which move slowly, every :data:`FORCE_EVERY` ticks.
"""

from __future__ import annotations

import math
import struct
from functools import partial
from typing import Any, Callable, Mapping, Protocol

import numpy as np

from ..protocol.wire import subfield
from .columns import field_block
from .records import RUNNER_RECORD, fill_status

_COUNTERS = struct.Struct("<3I")  # stale_imu_samples, repeated_states, force_calibrations
#: Reads between two refreshes of the foot-force offsets and gains (10: 50 Hz at 500 Hz); the
#: fault counters are read every tick.
FORCE_EVERY = 10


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
        self._buffer = buffer
        self._counters_at = subfield(RUNNER_RECORD, "stale_imu_samples")[1]
        self._force = field_block(buffer, RUNNER_RECORD, "force_offsets", "force_gains")
        self._force[:] = np.nan
        self._reads = FORCE_EVERY - 1  # the first read refreshes
        self.missing: set[str] = set()

    def read(self, controller: StatusSource) -> None:
        """Reads the controller's status of its last tick into the columns: the core's typed
        ``Status`` by attribute (only the logged fields are converted), a plain mapping (a test
        double's) by key."""
        st = controller.status()
        get: Callable[[str], Any] = (
            st.__getitem__ if isinstance(st, Mapping) else partial(getattr, st)
        )
        try:
            e = self._est
            e[0:3] = get("base_position")
            e[3:6] = get("base_velocity")
            e[6:9] = get("rpy")
            e[9:12] = get("plane_normal")
            e[12] = get("plane_d")
            f = self._flags
            f[0:4] = get("contacts")
            f[4:8] = get("scheduled_swing")
            self._prob[:] = get("contact_prob")
            self._forces[...] = get("forces")
            self._solves[0] = get("mpc_solves")
            age = get("mpc_solution_age_s")
            self._times[0] = get("last_solve_time_s")
            self._times[1] = math.nan if age is None else age
            # A counter beyond uint32 (99 days of events at 500 Hz) fails the pack: the slow
            # path below saturates it.
            _COUNTERS.pack_into(self._buffer, self._counters_at, get("stale_imu_samples"),
                                get("repeated_states"), get("force_calibrations"))
            # The force model moves slowly (air filter 0.3 s, stand windows 0.3 s): refreshed
            # every FORCE_EVERY reads, the record keeps the last values in between.
            self._reads += 1
            if self._reads >= FORCE_EVERY:
                self._reads = 0
                self._force[:] = get("force_offsets") + get("force_gains")
        except (KeyError, AttributeError, TypeError, ValueError, struct.error):
            # missing or mis-shaped
            self.clear()
            fill_status(self._row, st if isinstance(st, Mapping) else st.to_dict(), self.missing)

    def clear(self) -> None:
        """No status this tick: NaN floats, zero flags and counters."""
        self._est[:] = np.nan
        self._flags[:] = 0
        self._prob[:] = np.nan
        self._forces[...] = np.nan
        self._times[:] = np.nan
        self._solves[0] = 0
        _COUNTERS.pack_into(self._buffer, self._counters_at, 0, 0, 0)
        self._force[:] = np.nan
        self._reads = FORCE_EVERY - 1
