"""Values between the Go1 wire arrays and Python: fixed-point and float32 fields, and the
controller currency built from decoded arrays, with errors that name the field.

Fixed point is encoded as the SDK does (unitree_legged_sdk 3.8, ``cvttss2si``): the value is
stored as float32, multiplied by the scale and truncated toward zero. A result that does not fit
the wire integer raises :class:`~proprio_safe.go1.BadValueError` naming the field, motor,
value and allowed range; nothing wraps (the SDK itself wraps: tau 200 N m goes out as -14336).

The controller currency (:class:`~proprio_safe.lowlevel.LowState`,
:class:`~proprio_safe.lowlevel.MotorCommand`) is built from decoded wire arrays with the checks
of their ``validate`` methods, raised as :class:`~proprio_safe.go1.protocol.wire.BadValueError`.
"""

from __future__ import annotations

import math
import re
from typing import Callable, Sequence, Union

import numpy as np

from ...lowlevel import MODE_DAMPING, MODE_SERVO, NUM_MOTORS, LowState, MotorCommand
from .wire import BadValueError, subfield

BytesLike = Union[bytes, bytearray, memoryview]

F32_MAX = float(np.finfo(np.float32).max)


def snake_case_name(name: str) -> str:
    """SDK field name -> Python name: levelFlag -> level_flag, SN -> sn, BQ_NTC -> bq_ntc."""
    return re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", name).lower()


def describe_field(
    kind: str, dtype: np.dtype, path: tuple[str, ...], index: tuple[int, ...]
) -> str:
    """Readable field name with indices, e.g. ``LowCmd.motorCmd[3].tau``."""
    parts, rest = [kind], list(index)
    for name in path:
        sub = subfield(dtype, name)[0]
        label = name + "".join(f"[{rest.pop(0)}]" for _ in sub.shape)
        parts.append(label)
        dtype = sub.base
    return ".".join(parts)


def fixed_point_range(scale: float, wire_dtype: np.dtype) -> tuple[float, float]:
    """Open interval (lo, hi) of values that encode into ``wire_dtype`` at ``scale``."""
    info = np.iinfo(wire_dtype)
    return (info.min - 1) / scale, (info.max + 1) / scale


def first_bad_index(ok: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(~ok)[0])


def to_fixed(
    values: np.ndarray, scale: float, wire_dtype: np.dtype, describe: Callable[[tuple], str]
) -> np.ndarray:
    """trunc(float32(values) * scale) as ``wire_dtype``; BadValueError if it does not fit."""
    v = np.asarray(values, dtype=np.float64)
    lo, hi = fixed_point_range(scale, wire_dtype)
    expected = (
        f"expected {lo!r} < value < {hi!r} after rounding to float32; "
        f"{wire_dtype.name} in steps of {1.0 / scale:g}"
    )
    ok = np.abs(v) * scale < 2.0**40  # False for NaN/inf; keeps the float32 product finite
    if ok.all():
        wire = np.trunc(v.astype(np.float32) * np.float32(scale))
        info = np.iinfo(wire_dtype)
        ok = (wire >= info.min) & (wire <= info.max)
        if ok.all():
            return wire.astype(wire_dtype)
    idx = first_bad_index(ok)
    what = "is not finite" if not np.isfinite(v[idx]) else "is outside the wire range"
    raise BadValueError(f"{describe(idx)}: value {float(v[idx])!r} {what} ({expected})")


def to_float32(values: np.ndarray, describe: Callable[[tuple], str]) -> np.ndarray:
    """float32(values); BadValueError for non-finite values or values beyond float32."""
    v = np.asarray(values, dtype=np.float64)
    ok = np.abs(v) <= F32_MAX
    if ok.all():
        return v.astype(np.float32)
    idx = first_bad_index(ok)
    raise BadValueError(
        f"{describe(idx)}: value {float(v[idx])!r} is not a finite float32 "
        f"(expected |value| <= {F32_MAX:.6g})"
    )


def check_integers(arr: np.ndarray, dtype: np.dtype, label: str) -> None:
    info = np.iinfo(dtype)
    if arr.dtype.kind not in "biuf":
        raise BadValueError(f"{label}: dtype {arr.dtype} is not an integer type")
    as_float = arr.astype(np.float64)
    ok = np.isfinite(as_float) & (as_float == np.round(as_float))
    ok &= (arr >= info.min) & (arr <= info.max)
    if not ok.all():
        idx = first_bad_index(np.atleast_1d(ok))
        bad = np.atleast_1d(arr)[idx]
        suffix = "".join(f"[{i}]" for i in idx) if arr.ndim else ""
        raise BadValueError(
            f"{label}{suffix}: value {bad.item()!r} is not an integer in [{info.min}, {info.max}] "
            f"({dtype.name})"
        )


_QUATERNION_NORM_RANGE = (0.9, 1.1)  # the bounds LowState.validate enforces
#: The motor modes a command may carry (servo and damping).
COMMAND_MODES = frozenset((MODE_SERVO, MODE_DAMPING))


def motor_array(cmd: MotorCommand, name: str) -> np.ndarray:
    value = getattr(cmd, name)
    if isinstance(value, np.ndarray) and value.shape == (NUM_MOTORS,):
        return value
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise BadValueError(f"MotorCommand.{name}: {value!r} is not numeric") from None
    if arr.shape != (NUM_MOTORS,):
        raise BadValueError(f"MotorCommand.{name}: got shape {arr.shape}, expected (12,)")
    return arr


def mode_array(mode: object, label: str) -> np.ndarray:
    """The 12 mode bytes as uint8; BadValueError unless each is servo (0x0A) or damping (0x00),
    the only modes :meth:`MotorCommand.validate` accepts."""
    if isinstance(mode, np.ndarray) and mode.dtype == np.uint8 and mode.shape == (NUM_MOTORS,):
        arr = mode
    else:
        arr = np.asarray(mode)
        if arr.shape != (NUM_MOTORS,):
            raise BadValueError(f"{label}: got shape {arr.shape}, expected (12,)")
        check_integers(arr, np.dtype(np.uint8), label)
        arr = arr.astype(np.uint8)
    if not set(arr.tobytes()) <= COMMAND_MODES:
        i = next(i for i, m in enumerate(arr.tolist()) if m not in COMMAND_MODES)
        raise BadValueError(
            f"{label}[{i}]: mode 0x{int(arr[i]):02x} (expected 0x0A servo or 0x00 damping)"
        )
    return arr


def first_nonfinite(label: str, names: tuple[str, ...], arrays: tuple[np.ndarray, ...]) -> str:
    for name, arr in zip(names, arrays):
        bad = ~np.isfinite(arr)
        if bad.any():
            i = int(np.argmax(bad))
            return f"{label}.{name}[{i}]: value {float(arr[i])!r} is not finite (expected finite)"
    return f"{label}: a value is not finite (expected finite values)"


def motor_command_from_slots(q, dq, tau, kp, kd, mode) -> MotorCommand:
    """Builds a MotorCommand from decoded slot arrays, rejecting what MotorCommand forbids."""
    arrays = tuple(np.array(a, dtype=np.float64) for a in (q, dq, tau, kp, kd))
    names = ("q", "dq", "tau", "kp", "kd")
    if not all(np.isfinite(a).all() for a in arrays):
        raise BadValueError(first_nonfinite("LowCmd", names, arrays))
    for name, arr in zip(names[3:], arrays[3:]):
        if (arr < 0).any():
            i = int(np.argmax(arr < 0))
            raise BadValueError(
                f"LowCmd.{name}[{i}]: value {float(arr[i])!r} is negative (expected >= 0)"
            )
    q, dq, tau, kp, kd = arrays
    mode = mode_array(np.array(mode, dtype=np.uint8), "LowCmd.motorCmd.mode")
    return MotorCommand(tau=tau, q=q, dq=dq, kp=kp, kd=kd, mode=mode)


def low_state_from_arrays(
    quaternion, gyroscope, accelerometer, q, dq, tau_est, foot_force, tick, remote
):
    """Builds a LowState from decoded arrays, with the checks of ``LowState.validate``."""
    floats = tuple(
        np.array(a, dtype=np.float64) for a in (quaternion, gyroscope, accelerometer, q, dq)
    )
    names = ("quaternion", "gyroscope", "accelerometer", "q", "dq")
    if not all(np.isfinite(a).all() for a in floats):
        raise BadValueError(first_nonfinite("LowState", names, floats))
    quat, gyro, acc, q_, dq_ = floats
    return checked_low_state(
        quat, gyro, acc, q_, dq_, np.array(tau_est, dtype=np.float64),
        np.array(foot_force, np.float64), tick, remote,
    )


def check_unit_norm(quaternion: Sequence[float]) -> None:
    norm2 = sum(x * x for x in quaternion)
    lo, hi = _QUATERNION_NORM_RANGE
    if not lo * lo < norm2 < hi * hi:
        raise BadValueError(
            f"LowState.imu.quaternion: norm {math.sqrt(norm2):.4f} is not close to 1 "
            f"(expected {lo} < norm < {hi})"
        )


def checked_low_state(quat, gyro, acc, q, dq, tau_est, foot_force, tick, remote) -> LowState:
    check_unit_norm(quat.tolist())
    return LowState(
        quaternion=quat,
        gyroscope=gyro,
        accelerometer=acc,
        q=q,
        dq=dq,
        tau_est=tau_est,
        foot_force=foot_force,
        tick=int(tick),
        wireless_remote=bytes(remote),
    )


def state_array(state: LowState, name: str, size: int) -> np.ndarray:
    value = np.asarray(getattr(state, name), dtype=np.float64)
    if value.shape != (size,):
        raise BadValueError(f"LowState.{name}: got shape {value.shape}, expected ({size},)")
    return value
