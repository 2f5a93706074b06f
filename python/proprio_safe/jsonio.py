"""The one JSON writer of the package: strict, standard JSON with a stable layout.

Every JSON the package writes (command results, experiment results, log headers and trailers,
benchmark tables) goes through :func:`dumps` or :func:`write_json`:

- The output is RFC 8259 JSON: ``NaN`` and ``Infinity`` tokens never appear (``allow_nan=False``).
- A non-finite number is an error naming where it is (``$.mpc_solve_ms.median``), unless the
  caller declares that non-finite means "not measured" (``non_finite="null"``: the statistics
  of an empty sample, a timing of a loop that never ticked) and it becomes ``null``.
- numpy scalars and arrays, tuples, sets and paths become their JSON counterparts; any other
  type is an error naming its path and type (no ``default=str`` guessing).
- Keys are sorted and the indent fixed, so equal data gives equal bytes; files end in a newline.
"""

from __future__ import annotations

import enum
import json
import math
import os
from pathlib import Path
from typing import Any, Literal, Mapping, Optional

import numpy as np

from .errors import ProprioSafeError

#: What a non-finite float becomes: an error naming its path, or ``null``.
NonFinite = Literal["error", "null"]


class JsonValueError(ProprioSafeError, ValueError):
    """A value cannot be written as strict JSON; the message names its path (``$.a[2].b``)."""

    def __init__(self, where: str, message: str) -> None:
        super().__init__(f"{where}: {message}")
        self.where = where


def to_json_value(value: Any, *, non_finite: NonFinite = "error", where: str = "$") -> Any:
    """``value`` as plain JSON types (dict with str keys, list, str, int, float, bool, None).

    Raises :class:`JsonValueError` naming the path of the first non-finite float (with
    ``non_finite="error"``), of a key that is not a string or integer, or of a value of a type
    JSON has no counterpart for."""
    if non_finite not in ("error", "null"):
        raise ValueError(f"non_finite {non_finite!r} (expected 'error' or 'null')")
    return _convert(value, non_finite, where)


def _convert(value: Any, non_finite: NonFinite, where: str) -> Any:
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, enum.Enum) and not isinstance(value, (int, str)):
        raise JsonValueError(where, f"{value!r} is an Enum that is neither int nor str")
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        f = float(value)
        if math.isfinite(f):
            return f
        if non_finite == "null":
            return None
        raise JsonValueError(where, f"{f} is not a finite number (strict JSON has no NaN/inf)")
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for key, item in value.items():
            if isinstance(key, (bool, np.bool_)) or not isinstance(key, (str, int, np.integer)):
                raise JsonValueError(where, f"key {key!r} is not a string or an integer")
            name = str(int(key)) if isinstance(key, (int, np.integer)) else key
            out[name] = _convert(item, non_finite, f"{where}.{name}")
        return out
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return _convert(value.item(), non_finite, where)
        return [_convert(item, non_finite, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, (list, tuple)):
        return [_convert(item, non_finite, f"{where}[{i}]") for i, item in enumerate(value)]
    if isinstance(value, (set, frozenset)):
        items = sorted(value, key=repr)
        return [_convert(item, non_finite, f"{where}[{i}]") for i, item in enumerate(items)]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise JsonValueError(where, f"a {type(value).__name__} has no JSON counterpart")


def dumps(value: Any, *, non_finite: NonFinite = "error", indent: Optional[int] = 2) -> str:
    """Strict JSON text of ``value`` with sorted keys (``indent=None``: one line)."""
    return json.dumps(
        to_json_value(value, non_finite=non_finite), indent=indent, sort_keys=True,
        allow_nan=False,
    )


def write_json(
    path: str | os.PathLike[str], value: Any, *, non_finite: NonFinite = "error",
    indent: Optional[int] = 2,
) -> Path:
    """Writes :func:`dumps` of ``value`` and a newline to ``path`` (parent folders created);
    returns the path. Nothing is written when the value is rejected."""
    text = dumps(value, non_finite=non_finite, indent=indent)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text + "\n")
    return out
