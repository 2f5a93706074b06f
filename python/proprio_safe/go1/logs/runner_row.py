"""One :data:`~proprio_safe.go1.logs.records.RUNNER_RECORD` built in place, per tick, in a
preallocated buffer, then handed to the log with one copy (:meth:`LogWriter.append`).

Runs of consecutive columns go in together: the tick scalars up to ``state_tick`` and the user
command with one ``struct.pack_into`` each, the 50 LowState floats (quaternion .. foot_force)
and the 60 command floats (tau, q, dq, kp, kd) each into one float32 view, the link counters
with one pack. "No value" is written as :mod:`.records` defines it (NaN floats, mode 0xFF, gait
255, zero integers), so the file is the one :func:`~proprio_safe.go1.logs.log.read_log` and the
replay read.
"""

from __future__ import annotations

import struct
from typing import Optional

import numpy as np

from ...lowlevel import NUM_LEGS, NUM_MOTORS, LowState, MotorCommand
from ..link.connection import LinkCounters
from ..protocol.wire import subfield
from .columns import field_block
from .records import RUNNER_RECORD
from .status_columns import StatusColumns

#: user_gait when there is no user command.
NO_GAIT = 255

_HEAD = struct.Struct("<ddfQBBHBfI")  # t .. state_tick
_USER = struct.Struct("<fffB")  # user_vx, user_vy, user_yaw_rate, user_gait
_LINK = struct.Struct("<6I")  # link_received .. link_lost
_CAP = 2**32 - 1
_NAN = float("nan")


def _offset(name: str) -> int:
    return subfield(RUNNER_RECORD, name)[1]


def _check_layout() -> None:
    for s, first, last in ((_HEAD, "t", "state_tick"), (_USER, "user_vx", "user_gait"),
                           (_LINK, "link_received", "link_lost")):
        sub, at = subfield(RUNNER_RECORD, last)
        if _offset(first) + s.size != at + sub.itemsize:
            raise ValueError(f"RUNNER_RECORD: {first}..{last} is not packed as {s.format}")


_check_layout()
_USER_AT, _LINK_AT = _offset("user_vx"), _offset("link_received")
_REMOTE_AT = _offset("wireless_remote")
_REMOTE_LEN = subfield(RUNNER_RECORD, "wireless_remote")[0].itemsize
_NO_REMOTE = bytes(_REMOTE_LEN)


class RunnerRow:
    """The record of the current tick.

    Attributes:
        buffer: the record's bytes (what :meth:`LogWriter.append` copies).
        status: the status columns (:class:`~proprio_safe.go1.logs.status_columns.StatusColumns`).
    """

    def __init__(self) -> None:
        self.buffer = bytearray(RUNNER_RECORD.itemsize)
        self._state = field_block(self.buffer, RUNNER_RECORD, "quaternion", "foot_force")
        self._mode = field_block(self.buffer, RUNNER_RECORD, "cmd_mode", "cmd_mode")
        self._cmd = field_block(self.buffer, RUNNER_RECORD, "cmd_tau", "cmd_kd").reshape(5, -1)
        self.status = StatusColumns(self.buffer)

    def head(self, t: float, t_scheduled: float, work_s: float, loop_tick: int,
             runner_state: int, sent: int, safety: int, fresh: bool, state_age_s: float,
             state_tick: int) -> None:
        """The tick scalars (times in s)."""
        _HEAD.pack_into(self.buffer, 0, t, t_scheduled, work_s, loop_tick, runner_state, sent,
                        safety, fresh, state_age_s, state_tick)

    def state(self, state: Optional[LowState]) -> None:
        """The LowState floats and remote bytes (NaN and zeros for None; the tick is in
        :meth:`head`)."""
        s = self._state
        if state is None:
            s[:] = np.nan
            self.buffer[_REMOTE_AT : _REMOTE_AT + _REMOTE_LEN] = _NO_REMOTE
            return
        m = NUM_MOTORS
        s[0:4] = state.quaternion
        s[4:7] = state.gyroscope
        s[7:10] = state.accelerometer
        s[10 : 10 + m] = state.q
        s[10 + m : 10 + 2 * m] = state.dq
        s[10 + 2 * m : 10 + 3 * m] = state.tau_est
        s[10 + 3 * m : 10 + 3 * m + NUM_LEGS] = state.foot_force
        self.buffer[_REMOTE_AT : _REMOTE_AT + _REMOTE_LEN] = state.wireless_remote

    def user(self, vx: float, vy: float, yaw_rate: float, gait: int) -> None:
        """The user command (m/s, rad/s, gait index)."""
        _USER.pack_into(self.buffer, _USER_AT, vx, vy, yaw_rate, gait)

    def no_user(self) -> None:
        """No user command: NaN velocities, gait :data:`NO_GAIT`."""
        _USER.pack_into(self.buffer, _USER_AT, _NAN, _NAN, _NAN, NO_GAIT)

    def command(self, cmd: Optional[MotorCommand]) -> None:
        """The motor command (mode 0xFF and NaN for None)."""
        c = self._cmd
        if cmd is None:
            self._mode[:] = 0xFF
            c[...] = np.nan
            return
        self._mode[:] = cmd.mode
        c[0], c[1], c[2], c[3], c[4] = cmd.tau, cmd.q, cmd.dq, cmd.kp, cmd.kd

    def link(self, c: LinkCounters) -> None:
        """The link counters (cumulative, saturating at 2**32 - 1)."""
        _LINK.pack_into(
            self.buffer, _LINK_AT, min(c.received, _CAP), min(c.accepted, _CAP),
            min(c.bad_length + c.bad_head + c.crc_errors + c.bad_value, _CAP),
            min(c.stale, _CAP), min(c.duplicated, _CAP), min(c.lost, _CAP),
        )
