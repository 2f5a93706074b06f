"""Building the controller currency (:class:`~proprio_safe.lowlevel.LowState`,
:class:`~proprio_safe.lowlevel.MotorCommand`) from decoded wire arrays, with the checks of their
``validate`` methods raised as :class:`~proprio_safe.go1.wire.BadValueError`."""

from __future__ import annotations

import math

import numpy as np

from ..lowlevel import MODE_DAMPING, MODE_SERVO, NUM_MOTORS, LowState, MotorCommand
from .conversions import check_integers
from .wire import BadValueError

_QUATERNION_NORM_RANGE = (0.9, 1.1)  # the bounds LowState.validate enforces
_COMMAND_MODES = frozenset((MODE_SERVO, MODE_DAMPING))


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
    if not set(arr.tobytes()) <= _COMMAND_MODES:
        i = next(i for i, m in enumerate(arr.tolist()) if m not in _COMMAND_MODES)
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
    return checked_low_state(
        *floats, np.array(tau_est, dtype=np.float64), np.array(foot_force, np.float64), tick, remote
    )


def check_unit_norm(quaternion: list[float]) -> None:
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
