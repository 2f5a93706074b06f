"""Conversions between physical values and Go1 wire fields, with errors that name the field.

Fixed point is encoded as the SDK does (unitree_legged_sdk 3.8, ``cvttss2si``): the value is
stored as float32, multiplied by the scale and truncated toward zero. A result that does not fit
the wire integer raises :class:`~proprio_safe.go1.wire.BadValueError` naming the field, motor,
value and allowed range; nothing wraps (the SDK itself wraps: tau 200 N m goes out as -14336).
"""

from __future__ import annotations

import re
from typing import Callable, Union

import numpy as np

from .wire import BadValueError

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
        sub = dtype.fields[name][0]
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
