"""Typed, range-checked reading of one TOML table, with unknown-key detection.

Every accessor records the value it returns (defaults included) in :attr:`Fields.values`, so a
parsed scene can be written back out in normalised form.
"""

from __future__ import annotations

import math
from typing import Any, Iterable, Mapping, Optional, Sequence

from .errors import SceneError

_REQUIRED: Any = object()


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _range_text(lo: Optional[float], hi: Optional[float], lo_open: bool, hi_open: bool) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"{'<' if hi_open else '<='} {hi:g}")
    return " and ".join(parts)


class Fields:
    """Reader over one table; ``where`` is its key path (``""`` for the top level)."""

    def __init__(self, table: Any, where: str, source: str) -> None:
        self.where = where
        self.source = source
        if not isinstance(table, Mapping):
            raise self.error_at(where or "<top level>", "a table", table)
        self._table = table
        self._read: set[str] = set()
        self.values: dict[str, Any] = {}

    # ---- errors -------------------------------------------------------------------------------
    def key_path(self, key: str) -> str:
        """Full dotted key name, e.g. ``feature[2].angle_deg``."""
        return f"{self.where}.{key}" if self.where else key

    def error_at(self, path: str, expected: str, got: Any = _REQUIRED) -> SceneError:
        """Build a SceneError naming the source, the key path and what was expected."""
        got_text = "" if got is _REQUIRED else f", got {got!r}"
        return SceneError(f"{self.source}: {path}: expected {expected}{got_text}")

    def error(self, key: str, expected: str, got: Any = _REQUIRED) -> SceneError:
        """SceneError for ``key`` of this table."""
        return self.error_at(self.key_path(key), expected, got)

    # ---- raw access ---------------------------------------------------------------------------
    def has(self, key: str) -> bool:
        """Whether the table sets ``key``."""
        return key in self._table

    def declare(self, *keys: str) -> None:
        """Mark optional keys as known even when absent (for :meth:`finish`'s key list)."""
        self._read.update(keys)

    def _get(self, key: str, default: Any, expected: str) -> tuple[Any, bool]:
        self._read.add(key)
        if key in self._table:
            return self._table[key], True
        if default is _REQUIRED:
            raise self.error(key, f"{expected} (required key is missing)")
        return default, False

    # ---- typed accessors ----------------------------------------------------------------------
    def number(
        self,
        key: str,
        default: Any = _REQUIRED,
        *,
        lo: Optional[float] = None,
        hi: Optional[float] = None,
        lo_open: bool = False,
        hi_open: bool = False,
    ) -> float:
        """A finite number within the given range (TOML integers are accepted)."""
        rng = _range_text(lo, hi, lo_open, hi_open)
        expected = "a finite number" + (f" {rng}" if rng else "")
        value, _ = self._get(key, default, expected)
        if not _is_number(value) or not math.isfinite(value):
            raise self.error(key, expected, value)
        value = float(value)
        if (lo is not None and (value < lo or (lo_open and value == lo))) or (
            hi is not None and (value > hi or (hi_open and value == hi))
        ):
            raise self.error(key, expected, value)
        self.values[key] = value
        return value

    def integer(
        self,
        key: str,
        default: Any = _REQUIRED,
        *,
        lo: Optional[int] = None,
        hi: Optional[int] = None,
    ) -> int:
        """An integer within [lo, hi]."""
        rng = _range_text(lo, hi, False, False)
        expected = "an integer" + (f" {rng}" if rng else "")
        value, _ = self._get(key, default, expected)
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.error(key, expected, value)
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise self.error(key, expected, value)
        self.values[key] = value
        return value

    def boolean(self, key: str, default: Any = _REQUIRED) -> bool:
        """A boolean."""
        value, _ = self._get(key, default, "true or false")
        if not isinstance(value, bool):
            raise self.error(key, "true or false", value)
        self.values[key] = value
        return value

    def string(
        self, key: str, default: Any = _REQUIRED, *, choices: Optional[Sequence[str]] = None
    ) -> str:
        """A string, optionally one of ``choices``."""
        expected = "a string" if choices is None else f"one of {list(choices)}"
        value, _ = self._get(key, default, expected)
        if not isinstance(value, str) or (choices is not None and value not in choices):
            raise self.error(key, expected, value)
        self.values[key] = value
        return value

    def vec(
        self,
        key: str,
        n: int,
        default: Any = _REQUIRED,
        *,
        lo: Optional[float] = None,
        hi: Optional[float] = None,
        lo_open: bool = False,
        what: str = "",
    ) -> tuple[float, ...]:
        """A list of ``n`` finite numbers, each within the range."""
        rng = _range_text(lo, hi, lo_open, False)
        expected = f"a list of {n} finite numbers" + (f" {what}" if what else "")
        if rng:
            expected += f", each {rng}"
        value, _ = self._get(key, default, expected)
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise self.error(key, expected, value)
        for v in value:
            if not _is_number(v) or not math.isfinite(v):
                raise self.error(key, expected, value)
            if (lo is not None and (v < lo or (lo_open and v == lo))) or (
                hi is not None and v > hi
            ):
                raise self.error(key, expected, value)
        out = tuple(float(v) for v in value)
        self.values[key] = list(out)
        return out

    def interval(
        self,
        key: str,
        default: Any,
        *,
        lo: float,
        hi: Optional[float] = None,
        lo_open: bool = False,
    ) -> tuple[float, float]:
        """A ``[min, max]`` pair with ``min <= max``, both in range."""
        a, b = self.vec(key, 2, default, lo=lo, hi=hi, lo_open=lo_open, what="[min, max]")
        if a > b:
            raise self.error(key, "[min, max] with min <= max", [a, b])
        return a, b

    def str_list(self, key: str, choices: Sequence[str], default: Any = _REQUIRED) -> list[str]:
        """A non-empty list of distinct strings, each one of ``choices``."""
        expected = f"a non-empty list of distinct names from {list(choices)}"
        value, _ = self._get(key, default, expected)
        if (
            not isinstance(value, list)
            or not value
            or any(not isinstance(v, str) or v not in choices for v in value)
            or len(set(value)) != len(value)
        ):
            raise self.error(key, expected, value)
        self.values[key] = list(value)
        return list(value)

    def raw(self, key: str, default: Any = _REQUIRED) -> Any:
        """The unchecked value (the caller validates it); not recorded in :attr:`values`."""
        value, _ = self._get(key, default, "a value")
        return value

    def table(self, key: str) -> Optional[Fields]:
        """A nested table as a Fields reader, or None if absent."""
        self._read.add(key)
        if key not in self._table:
            return None
        return Fields(self._table[key], self.key_path(key), self.source)

    # ---- completion ---------------------------------------------------------------------------
    def finish(self, extra_allowed: Iterable[str] = ()) -> None:
        """Raise for any key that no accessor asked for (typos, unsupported options)."""
        allowed = self._read | set(extra_allowed)
        for key in self._table:
            if key not in allowed:
                raise SceneError(
                    f"{self.source}: {self.key_path(key)}: unknown key; "
                    f"expected one of {sorted(allowed)}"
                )
