"""Precompiled ``struct`` layouts that read the per-tick fields of a Go1 packet in one call.

The per-tick decoders (:mod:`.codec`) need a few dozen scattered fields of a
614- or 807-byte packet. One :class:`struct.Struct` whose format skips the bytes in between
reads them all with a single C call (``unpack_from``), instead of one numpy view copy per
field; the offsets come from the wire dtypes (:mod:`proprio_safe.go1.protocol.wire`), so the layouts
cannot drift from them.
"""

from __future__ import annotations

import struct
from typing import Sequence

import numpy as np

from ...lowlevel import NUM_LEGS, NUM_MOTORS
from .wire import (
    LOW_CMD_DTYPE,
    LOW_STATE_DTYPE,
    MOTOR_CMD_DTYPE,
    MOTOR_STATE_DTYPE,
    WIRELESS_REMOTE_LENGTH,
    field_offset,
)


def gather_struct(fields: Sequence[tuple[int, str]]) -> struct.Struct:
    """A little-endian Struct reading the ``(byte offset, struct code)`` fields in offset order
    and skipping every byte between them. ValueError if two fields overlap."""
    parts, at = ["<"], 0
    for offset, code in sorted(fields):
        if offset < at:
            raise ValueError(f"gather_struct: field {code!r} at {offset} overlaps byte {at - 1}")
        if offset > at:
            parts.append(f"{offset - at}x")
        parts.append(code)
        at = offset + struct.calcsize("<" + code)
    return struct.Struct("".join(parts))


_STATE_SLOT = field_offset(LOW_STATE_DTYPE, ("motorState",))
_STATE_STRIDE = MOTOR_STATE_DTYPE.itemsize
_IMU_FLOATS = 10  # quaternion, gyroscope, accelerometer

#: LowState fields a controller-side LowState carries: IMU (10 floats), then per motor 0..11
#: q, dq (float32) and tauEst (int16, 1/256 N m), footForce (4 int16), tick, wirelessRemote.
LOW_STATE_STRUCT = gather_struct(
    [(field_offset(LOW_STATE_DTYPE, ("imu",)), f"{_IMU_FLOATS}f")]
    + [
        (_STATE_SLOT + i * _STATE_STRIDE + field_offset(MOTOR_STATE_DTYPE, (name,)), code)
        for i in range(NUM_MOTORS)
        for name, code in (("q", "f"), ("dq", "f"), ("tauEst", "h"))
    ]
    + [
        (field_offset(LOW_STATE_DTYPE, ("footForce",)), f"{NUM_LEGS}h"),
        (field_offset(LOW_STATE_DTYPE, ("tick",)), "I"),
        (field_offset(LOW_STATE_DTYPE, ("wirelessRemote",)), f"{WIRELESS_REMOTE_LENGTH}s"),
    ]
)
#: Numeric values of LOW_STATE_STRUCT (before tick and remote).
LOW_STATE_NUMERIC = _IMU_FLOATS + 3 * NUM_MOTORS + NUM_LEGS
#: Index into the numeric values, in the order quaternion(4), gyroscope(3), accelerometer(3),
#: q(12), dq(12), tauEst(12), footForce(4).
LOW_STATE_ORDER = np.array(
    list(range(_IMU_FLOATS))
    + [_IMU_FLOATS + 3 * i + k for k in range(3) for i in range(NUM_MOTORS)]
    + list(range(_IMU_FLOATS + 3 * NUM_MOTORS, LOW_STATE_NUMERIC))
)
_CMD_SLOT = field_offset(LOW_CMD_DTYPE, ("motorCmd",))
_CMD_STRIDE = MOTOR_CMD_DTYPE.itemsize

#: LowCmd motor slots 0..11: mode (uint8), q, dq (float32), tau, Kp, Kd (int16 fixed point).
LOW_CMD_STRUCT = gather_struct(
    [
        (_CMD_SLOT + i * _CMD_STRIDE + field_offset(MOTOR_CMD_DTYPE, (name,)), code)
        for i in range(NUM_MOTORS)
        for name, code in (("mode", "B"), ("q", "f"), ("dq", "f"), ("tau", "h"), ("Kp", "h"),
                           ("Kd", "h"))
    ]
)
#: Index into LOW_CMD_STRUCT's values, in the order q, dq, tau, Kp, Kd (12 each).
LOW_CMD_ORDER = np.array([6 * i + k for k in range(1, 6) for i in range(NUM_MOTORS)])
