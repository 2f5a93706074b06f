"""Axis definitions of a campaign spec and their values.

An axis is written in ``[axes]`` under its key, in one of these forms:

* a list, ``[0.1, 0.2]``, or ``{ values = [...] }``: those values;
* ``{ range = [start, stop], step = s }``: start, start + s, ... up to and including stop
  (integers when start, stop and step are; ``step`` defaults to 1);
* ``{ linspace = [lo, hi], num = n }``: n evenly spaced values from lo to hi inclusive;
* sampled (needs ``campaign.samples``): ``{ uniform = [lo, hi] }`` (float),
  ``{ randint = [lo, hi] }`` (integer in [lo, hi]) or ``{ choice = [...] }``.

Grid axes span a product; sampled axes are drawn once per row from one seeded generator, in
row order, so the drawn values are part of the row and the run stays a pure function of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence, Union

import numpy as np

from ..errors import ProprioSafeError

Value = Union[bool, int, float, str]

#: Decimal digits kept on computed floats (ranges, linspace, uniform draws), so 0.1 + 0.2 is
#: stored as 0.3 and a value reads the same in the table as in the spec.
DIGITS = 10

_GRID_FORMS = ("values", "range", "linspace")
_SAMPLED_FORMS = ("uniform", "randint", "choice")


class AxisError(ProprioSafeError, ValueError):
    """A malformed axis; the message names the axis key."""


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _kind(values: Sequence[Any], where: str) -> str:
    """The column type of ``values``: ``bool``, ``int``, ``float`` or ``str`` (ints and floats
    mixed make ``float``)."""
    if not values:
        raise AxisError(f"{where}: expected at least one value")
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, str) for v in values):
        return "str"
    if all(_is_number(v) for v in values):
        return "int" if all(isinstance(v, int) for v in values) else "float"
    raise AxisError(
        f"{where}: {list(values)!r} (expected finite numbers, booleans or strings, all of one kind)"
    )


@dataclass(frozen=True)
class Axis:
    """One axis: its ``key``, its column ``kind`` (bool, int, float, str), whether it is
    ``sampled``, and either the grid ``values`` or the sampler ``form`` and ``args``."""

    key: str
    kind: str
    sampled: bool
    values: tuple[Value, ...] = ()
    form: str = "values"
    args: tuple[Any, ...] = ()

    def draw(self, rng: np.random.Generator) -> Value:
        """One sampled value from ``rng`` (sampled axes only)."""
        if self.form == "uniform":
            lo, hi = self.args
            return round(float(rng.uniform(lo, hi)), DIGITS)
        if self.form == "randint":
            lo, hi = self.args
            return int(rng.integers(lo, hi, endpoint=True))
        return self.args[int(rng.integers(len(self.args)))]


def _pair(where: str, v: Any) -> tuple[float, float]:
    if not (isinstance(v, list) and len(v) == 2 and all(_is_number(x) for x in v)):
        raise AxisError(f"{where}: {v!r} (expected [low, high], two finite numbers)")
    return v[0], v[1]


def _range(where: str, d: Mapping[str, Any]) -> tuple[Value, ...]:
    start, stop = _pair(f"{where}.range", d["range"])
    step = d.get("step", 1)
    if not _is_number(step) or step <= 0:
        raise AxisError(f"{where}.step: {step!r} (expected a number > 0)")
    if stop < start:
        raise AxisError(f"{where}.range: {d['range']!r} (expected start <= stop)")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 1_000_000:
        raise AxisError(f"{where}: {n} values (expected at most 1e6)")
    if all(isinstance(v, int) for v in (start, stop, step)):
        return tuple(int(start + i * step) for i in range(n))
    return tuple(round(start + i * step, DIGITS) for i in range(n))


def _linspace(where: str, d: Mapping[str, Any]) -> tuple[Value, ...]:
    lo, hi = _pair(f"{where}.linspace", d["linspace"])
    num = d.get("num")
    if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= 1_000_000:
        raise AxisError(f"{where}.num: {num!r} (expected an integer in [1, 1e6])")
    return tuple(round(float(v), DIGITS) for v in np.linspace(lo, hi, num))


def parse_axis(key: str, spec: Any) -> Axis:
    """An :class:`Axis` from its TOML value (see the module docs); :class:`AxisError` naming
    ``axes.<key>`` when malformed."""
    where = f"axes.{key}"
    if isinstance(spec, list):
        spec = {"values": spec}
    if not isinstance(spec, Mapping):
        raise AxisError(
            f"{where}: {spec!r} (expected a list of values or a table with one of "
            f"{', '.join(_GRID_FORMS + _SAMPLED_FORMS)})"
        )
    forms = [f for f in _GRID_FORMS + _SAMPLED_FORMS if f in spec]
    if len(forms) != 1:
        raise AxisError(
            f"{where}: expected exactly one of {', '.join(_GRID_FORMS + _SAMPLED_FORMS)}, "
            f"got {', '.join(sorted(spec)) or 'none'}"
        )
    form = forms[0]
    allowed = {"range": {"range", "step"}, "linspace": {"linspace", "num"}}.get(form, {form})
    extra = sorted(set(spec) - allowed)
    if extra:
        raise AxisError(f"{where}.{extra[0]}: unknown key with {form} (expected {sorted(allowed)})")
    if form == "values":
        values = spec["values"]
        if not isinstance(values, list):
            raise AxisError(f"{where}.values: {values!r} (expected a list)")
        kind = _kind(values, where)
        vals = tuple(float(v) if kind == "float" else v for v in values)
        if len(set(vals)) != len(vals):
            raise AxisError(f"{where}: {values!r} has repeated values")
        return Axis(key, kind, False, vals)
    if form in ("range", "linspace"):
        vals = _range(where, spec) if form == "range" else _linspace(where, spec)
        return Axis(key, _kind(vals, where), False, vals)
    if form == "choice":
        choices = spec["choice"]
        if not isinstance(choices, list):
            raise AxisError(f"{where}.choice: {choices!r} (expected a list)")
        kind = _kind(choices, where)
        return Axis(key, kind, True, form=form,
                    args=tuple(float(v) if kind == "float" else v for v in choices))
    lo, hi = _pair(f"{where}.{form}", spec[form])
    if hi < lo:
        raise AxisError(f"{where}.{form}: {spec[form]!r} (expected low <= high)")
    if form == "randint":
        if not (isinstance(lo, int) and isinstance(hi, int)):
            raise AxisError(f"{where}.randint: {spec[form]!r} (expected two integers)")
        return Axis(key, "int", True, form=form, args=(lo, hi))
    return Axis(key, "float", True, form=form, args=(float(lo), float(hi)))


def flatten_axes(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """``[axes]`` with nested tables (``[axes.config.safety]``) flattened to dotted keys; a table
    that is an axis definition (has one of the form keys) is a leaf."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and not any(
            f in value for f in _GRID_FORMS + _SAMPLED_FORMS
        ):
            out.update(flatten_axes(value, f"{path}."))
        else:
            out[path] = value
    return out
