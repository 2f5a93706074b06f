"""Byte layouts of the Go1 low-level UDP packets (unitree_legged_sdk 3.8, Go1) as numpy dtypes.

The dtypes are packed (no padding) and little-endian, so ``np.frombuffer(packet, LOW_STATE_DTYPE)``
views a received 807-byte datagram field by field. Field names are the SDK's (``comm.h``), so a
wire record reads like the C struct; offsets are the wire offsets, which differ from the in-memory
SDK structs because the library packs ``tau``/``Kp``/``Kd``/``tauEst``/``ddq`` into int16 fixed
point and ``cell_vol`` into uint8 before sending.

Fixed-point encodings (value on the wire = trunc(physical x scale), truncation toward zero, as the
library's ``cvttss2si``): see :data:`LOW_CMD_FIXED_POINT` and :data:`LOW_STATE_FIXED_POINT`.
"""

from __future__ import annotations

import numpy as np

from ...errors import ProprioSafeError

HEAD = b"\xfe\xef"
LEVEL_LOWLEVEL = 0xFF
LEVEL_HIGHLEVEL = 0xEE

#: Number of motor slots in a LowCmd/LowState; only 0..11 are the Go1's legs.
NUM_MOTOR_SLOTS = 20

#: Sentinel positions/velocities meaning "no position/velocity target" (comm.h).
POS_STOP_F = 2.146e9
VEL_STOP_F = 16000.0

LOW_CMD_LENGTH = 614
LOW_STATE_LENGTH = 807
WIRELESS_REMOTE_LENGTH = 40

MOTOR_CMD_DTYPE = np.dtype(
    [
        ("mode", "u1"),
        ("q", "<f4"),
        ("dq", "<f4"),
        ("tau", "<i2"),
        ("Kp", "<i2"),
        ("Kd", "<i2"),
        ("reserve", "<u4", (3,)),
    ]
)

MOTOR_STATE_DTYPE = np.dtype(
    [
        ("mode", "u1"),
        ("q", "<f4"),
        ("dq", "<f4"),
        ("ddq", "<i2"),
        ("tauEst", "<i2"),
        ("q_raw", "<f4"),
        ("dq_raw", "<f4"),
        ("ddq_raw", "<i2"),
        ("temperature", "i1"),
        ("reserve", "<u4", (2,)),
    ]
)

IMU_DTYPE = np.dtype(
    [
        ("quaternion", "<f4", (4,)),
        ("gyroscope", "<f4", (3,)),
        ("accelerometer", "<f4", (3,)),
        ("rpy", "<f4", (3,)),
        ("temperature", "i1"),
    ]
)

BMS_CMD_DTYPE = np.dtype([("off", "u1"), ("reserve", "u1", (3,))])

BMS_STATE_DTYPE = np.dtype(
    [
        ("version_h", "u1"),
        ("version_l", "u1"),
        ("bms_status", "u1"),
        ("SOC", "u1"),
        ("current", "<i4"),
        ("cycle", "<u2"),
        ("BQ_NTC", "i1", (2,)),
        ("MCU_NTC", "i1", (2,)),
        ("cell_vol", "u1", (10,)),
    ]
)

_HEADER_FIELDS = [
    ("head", "u1", (2,)),
    ("levelFlag", "u1"),
    ("frameReserve", "u1"),
    ("SN", "<u4", (2,)),
    ("version", "<u4", (2,)),
    ("bandWidth", "<u2"),
]

LOW_CMD_DTYPE = np.dtype(
    [
        *_HEADER_FIELDS,
        ("motorCmd", MOTOR_CMD_DTYPE, (NUM_MOTOR_SLOTS,)),
        ("bms", BMS_CMD_DTYPE),
        ("wirelessRemote", "u1", (WIRELESS_REMOTE_LENGTH,)),
        ("reserve", "<u4"),
        ("crc", "<u4"),
    ]
)

LOW_STATE_DTYPE = np.dtype(
    [
        *_HEADER_FIELDS,
        ("imu", IMU_DTYPE),
        ("motorState", MOTOR_STATE_DTYPE, (NUM_MOTOR_SLOTS,)),
        ("bms", BMS_STATE_DTYPE),
        ("footForce", "<i2", (4,)),
        ("footForceEst", "<i2", (4,)),
        ("tick", "<u4"),
        ("wirelessRemote", "u1", (WIRELESS_REMOTE_LENGTH,)),
        ("reserve", "<u4"),
        ("crc", "<u4"),
    ]
)

#: The wireless remote's 40 bytes (joystick.h): buttons bitfield, five analog axes, idle bytes.
WIRELESS_REMOTE_DTYPE = np.dtype(
    [
        ("head", "u1", (2,)),
        ("btn", "<u2"),
        ("lx", "<f4"),
        ("rx", "<f4"),
        ("ry", "<f4"),
        ("L2", "<f4"),
        ("ly", "<f4"),
        ("idle", "u1", (16,)),
    ]
)

#: Fixed-point fields of a LowCmd: (path, scale), wire = trunc(value * scale) as int16.
LOW_CMD_FIXED_POINT: dict[tuple[str, ...], float] = {
    ("motorCmd", "tau"): 256.0,
    ("motorCmd", "Kp"): 32.0,
    ("motorCmd", "Kd"): 16.0,
}

#: Fixed-point fields of a LowState: ``tauEst`` in 1/256 N m, ``ddq``/``ddq_raw`` as integers,
#: ``cell_vol`` in units of 32 mV (the SDK multiplies the wire byte by 32).
LOW_STATE_FIXED_POINT: dict[tuple[str, ...], float] = {
    ("motorState", "ddq"): 1.0,
    ("motorState", "tauEst"): 256.0,
    ("motorState", "ddq_raw"): 1.0,
    ("bms", "cell_vol"): 1.0 / 32.0,
}

#: Number of 32-bit words the CRC covers: (length >> 2) - 1 (docs/go1_facts.md, "Packet CRC").
LOW_CMD_CRC_WORDS = (LOW_CMD_LENGTH >> 2) - 1
LOW_STATE_CRC_WORDS = (LOW_STATE_LENGTH >> 2) - 1


class ProtocolError(ProprioSafeError, ValueError):
    """A packet could not be encoded or decoded: wrong length, head, level flag or CRC, a value
    outside what its wire field can hold, or a non-finite number where a finite one is required.
    The message names the field (and motor index), the value and what was expected."""


class BadLengthError(ProtocolError):
    """A datagram's length is not the packet's wire length."""


class BadHeadError(ProtocolError):
    """The head bytes are not FE EF or the level flag is not the low-level one (0xFF)."""


class CrcError(ProtocolError):
    """The CRC stored in the packet differs from the CRC of its bytes."""


class BadValueError(ProtocolError):
    """A field's value cannot be represented on the wire, or a decoded value is unusable
    (non-finite, negative gain, non-unit quaternion)."""


def subfield(dtype: np.dtype, name: str) -> tuple[np.dtype, int]:
    """The dtype and byte offset of the field ``name`` of the structured ``dtype``; KeyError
    naming both if there is no such field."""
    fields = dtype.fields
    if fields is None or name not in fields:
        raise KeyError(f"{name!r} is not a field of {dtype}")
    sub, offset = fields[name][:2]
    return sub, offset


def field_offset(dtype: np.dtype, path: tuple[str, ...]) -> int:
    """Byte offset of a (nested) field, e.g. ``("motorState", "q")`` -> offset in slot 0."""
    offset = 0
    for name in path:
        sub, off = subfield(dtype, name)
        offset += off
        dtype = sub.base
    return offset


def _check_lengths() -> None:
    sizes = {
        "MOTOR_CMD_DTYPE": (MOTOR_CMD_DTYPE.itemsize, 27),
        "MOTOR_STATE_DTYPE": (MOTOR_STATE_DTYPE.itemsize, 32),
        "IMU_DTYPE": (IMU_DTYPE.itemsize, 53),
        "BMS_STATE_DTYPE": (BMS_STATE_DTYPE.itemsize, 24),
        "LOW_CMD_DTYPE": (LOW_CMD_DTYPE.itemsize, LOW_CMD_LENGTH),
        "LOW_STATE_DTYPE": (LOW_STATE_DTYPE.itemsize, LOW_STATE_LENGTH),
        "WIRELESS_REMOTE_DTYPE": (WIRELESS_REMOTE_DTYPE.itemsize, WIRELESS_REMOTE_LENGTH),
    }
    for name, (got, want) in sizes.items():
        if got != want:
            raise AssertionError(f"{name} is {got} bytes, the wire needs {want}")


_check_lengths()
