"""Typed configuration of the controller and estimator.

A configuration is a tree of frozen dataclasses whose field names are the keys of the Rust
core's configuration schema (``_core.config_schema()``): every default, bound, unit and doc
string below comes from the core, none is restated here, and validation is the core's
(``_core.normalize_config``). :func:`load_config` reads a TOML file whose tables mirror the tree
(``[contact]``, ``[safety]``, ``[mpc]``, ...); :meth:`ControllerConfig.to_dict` gives the nested
dict the core takes. Unknown keys, wrong kinds and out-of-range values raise
:class:`~proprio_safe.errors.ConfigError` naming the key, the same error on every path (TOML
file, :meth:`ControllerConfig.from_dict` / :meth:`ControllerConfig.replace`, or the core's
bindings called directly). docs/configuration.md lists the keys and where their defaults come
from (paper Tables I and II for safety and contact).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import sys
from dataclasses import dataclass, field, fields
from typing import (
    TYPE_CHECKING,
    Any,
    Callable,
    ClassVar,
    Mapping,
    Optional,
    Sequence,
    TypeVar,
    cast,
)

from . import _core
from .errors import ConfigError

if TYPE_CHECKING:
    from typing_extensions import dataclass_transform
else:

    def dataclass_transform(**_: Any) -> Callable[[Any], Any]:
        """Marks :class:`_Table` for type checkers only (PEP 681); a no-op at run time."""
        return lambda cls: cls


if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

__all__ = [
    "ConfigError",
    "ContactConfig",
    "ControllerConfig",
    "EstimatorConfig",
    "GaitConfig",
    "MpcConfig",
    "SafetyConfig",
    "SwingConfig",
    "config_from_dict",
    "load_config",
    "schema",
]

_SCHEMA: dict[str, dict[str, dict[str, Any]]] = _core.config_schema()


def schema() -> dict[str, dict[str, dict[str, Any]]]:
    """The core's configuration schema: {table ("" = top level): {key: spec}}, each spec with
    ``kind``, ``default``, ``unit``, ``doc``, ``bounds`` (lo, hi) and ``open`` (lo, hi open)
    for numbers, ``choices`` for names and ``length`` for arrays."""
    return {t: {k: dict(v) for k, v in keys.items()} for t, keys in _SCHEMA.items()}


#: Stands for "the core's default" in a field declaration; :class:`_Table` replaces it by the
#: schema's default of the key (so the class body names each key once and states no number).
_CORE: Any = object()

_T = TypeVar("_T", bound="_Table")


def _reject_unknown(table: str, key: str) -> None:
    """Raises the core's ConfigError for an unknown ``table.key`` (the message every path
    gives: the key and the valid ones)."""
    _core.normalize_config({table: {key: None}} if table else {key: None})
    raise ConfigError(f"{key}: unknown key")  # pragma: no cover - the core raises first


@dataclass_transform(frozen_default=True, field_specifiers=(field,))
class _Table:
    """Base of the configuration tables: ``class X(_Table, table="mpc")`` makes ``X`` a frozen
    dataclass of the schema table ``mpc`` whose ``_CORE`` fields take the core's defaults, whose
    docstring lists the keys with the core's unit and doc, and whose constructor (and so
    ``dataclasses.replace``) raises the core's :class:`ConfigError` for an unknown key."""

    _table: ClassVar[str]

    def __init_subclass__(cls, *, table: str, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        cls._table = table
        for key in cls.__dict__.get("__annotations__", {}):
            if cls.__dict__.get(key) is _CORE:
                setattr(cls, key, _SCHEMA[table][key]["default"])
        dataclass(frozen=True)(cls)
        lines = [(cls.__doc__ or "").rstrip(), "", "Attributes:"]
        for key, spec in _SCHEMA[table].items():
            unit = f", {spec['unit']}" if spec["unit"] not in ("", "-") else ""
            lines.append(f"    {key}: {spec['doc']}{unit}.")
        cls.__doc__ = "\n".join(lines)
        init = cls.__init__
        names = frozenset(f.name for f in fields(cast(Any, cls)))

        @functools.wraps(init)
        def checked_init(self: Any, *args: Any, **changes: Any) -> None:
            for key in changes.keys() - names:
                _reject_unknown(table, key)
            init(self, *args, **changes)

        cls.__init__ = checked_init  # type: ignore[method-assign]

    def validate(self: _T) -> _T:
        """Checks the table by the core (the other tables at their defaults); returns self.
        Raises ConfigError naming the key."""
        _core.normalize_config({self._table: _to_plain(dataclasses.asdict(cast(Any, self)))})
        return self


class ContactConfig(_Table, table="contact"):
    """Contact probability fusion, paper eq. 3-6 (Table II).

    ``P(c) = k_pos P_pos + k_force P_force`` with ``P_pos`` falling with the signed distance of
    the foot to the support plane and ``P_force`` rising with the force reading.
    """

    k_pos: float = _CORE
    k_force: float = _CORE
    sigma_pos: float = _CORE
    p_mid: float = _CORE
    sigma_force: float = _CORE
    f_mid: float = _CORE
    force_scale: float = _CORE
    on_threshold: float = _CORE
    off_threshold: float = _CORE


class SafetyConfig(_Table, table="safety"):
    """Terrain-informed control barrier functions, paper Sec. IV (Table I)."""

    global_cbf: bool = _CORE
    local_cbf: bool = _CORE
    h_thr: float = _CORE
    l_min: float = _CORE
    l_max: float = _CORE
    theta_thr: float = _CORE
    gamma: float = _CORE
    delta_pitch: float = _CORE
    delta_roll: float = _CORE
    alpha_global: float = _CORE
    alpha_local: float = _CORE
    corridor_half_width: float = _CORE
    preset: str = _CORE


class MpcConfig(_Table, table="mpc"):
    """Convex single-rigid-body MPC over ground reaction forces (paper eq. MPC).

    ``execution`` and ``latency_ticks``: docs/async_mpc.md; for ``latency_ticks`` see also
    :func:`proprio_safe.controller.latency_ticks_for`.
    """

    horizon: int = _CORE
    dt: float = _CORE
    q_weights: tuple[float, ...] = _CORE
    r_weight: float = _CORE
    mu: float = _CORE
    f_min: float = _CORE
    f_max: float = _CORE
    slack_linear: float = _CORE
    slack_quadratic: float = _CORE
    tol: float = _CORE
    max_iter: int = _CORE
    solve_every_ticks: int = _CORE
    execution: str = _CORE
    latency_ticks: Optional[int] = _CORE
    formulation: str = _CORE
    active_set: bool = _CORE


class GaitConfig(_Table, table="gait"):
    """Gait timing (period and stance fraction per gait)."""

    trot_period: float = _CORE
    trot_duty: float = _CORE
    walk_period: float = _CORE
    walk_duty: float = _CORE
    pace_period: float = _CORE
    pace_duty: float = _CORE
    bound_period: float = _CORE
    bound_duty: float = _CORE


class SwingConfig(_Table, table="swing"):
    """Footsteps and swing-leg control."""

    apex_height: float = _CORE
    clearance: float = _CORE
    raibert_gain: float = _CORE
    foothold_clamp: float = _CORE
    kp: float = _CORE
    kd: float = _CORE
    joint_kd: float = _CORE


class EstimatorConfig(_Table, table="estimator"):
    """State and terrain estimation (paper Sec. III)."""

    mode: str = _CORE
    map_method: str = _CORE
    resolution: float = _CORE
    map_size: float = _CORE
    foot_radius: float = _CORE
    foot_compliance: float = _CORE
    touchdown_ramp_s: float = _CORE


#: The tables of the tree and their dataclasses, in the schema's order.
SECTIONS: Mapping[str, type] = {
    "contact": ContactConfig,
    "safety": SafetyConfig,
    "mpc": MpcConfig,
    "gait": GaitConfig,
    "swing": SwingConfig,
    "estimator": EstimatorConfig,
}


class ControllerConfig(_Table, table=""):
    """Everything the :class:`proprio_safe.Controller` needs: the top-level keys below and the
    tables ``contact``, ``safety``, ``mpc``, ``gait``, ``swing`` and ``estimator``."""

    state_source: str = _CORE
    mass: float = _CORE
    contact: ContactConfig = field(default_factory=ContactConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    mpc: MpcConfig = field(default_factory=MpcConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    swing: SwingConfig = field(default_factory=SwingConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def validate(self) -> ControllerConfig:
        """Checks every value by the core; returns self. Raises :class:`ConfigError` naming
        the key."""
        _core.normalize_config(self.to_dict())
        return self

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict (tuples become lists), the form the Rust core takes."""
        return _to_plain(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ControllerConfig:
        """A validated configuration from a partial nested mapping (absent keys keep the
        core's defaults). Raises :class:`ConfigError` naming an unknown or bad key."""
        return _from_full(_core.normalize_config(dict(data)))

    def replace(self, **changes: Any) -> ControllerConfig:
        """A copy with top-level fields replaced (sub-configs replaced whole, as dataclasses or
        as mappings of their keys); validated by the core. An unknown field raises
        :class:`ConfigError` naming it."""
        data = self.to_dict()
        for key, value in changes.items():
            is_table = dataclasses.is_dataclass(value) and not isinstance(value, type)
            data[key] = _to_plain(dataclasses.asdict(value) if is_table else value)
        return ControllerConfig.from_dict(data)


def _from_full(data: Mapping[str, Any]) -> ControllerConfig:
    """The dataclass tree of the core's full nested dict (``_core.normalize_config``)."""
    tables = {
        name: cls(**{k: tuple(v) if isinstance(v, (list, tuple)) else v
                     for k, v in data[name].items()})
        for name, cls in SECTIONS.items()
    }
    top = {k: data[k] for k in _SCHEMA[""]}
    return ControllerConfig(**top, **tables)


def _to_plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_plain(v) for v in value]
    return value


_V = TypeVar("_V")


def bounded(default: _V, lo: float, hi: float, *, lo_open: bool = False) -> _V:
    """A field of a package dataclass other than the controller's (e.g. the runner's) with the
    interval its value must lie in, ``[lo, hi]`` (``(lo, hi]`` with ``lo_open``), checked by
    :func:`check_fields`; its kind is that of ``default``."""
    return field(default=default, metadata={"bounds": (lo, hi, lo_open)})


def one_of(default: str, choices: Sequence[str]) -> str:
    """A string field whose value must be one of ``choices`` (checked by :func:`check_fields`)."""
    return field(default=default, metadata={"choices": tuple(choices)})


def _checked_kind(path: str, default: Any, value: Any) -> Any:
    """``value`` in the kind of ``default`` (bool, int, float, str, tuple of numbers; an int is
    taken for a float); ConfigError naming ``path`` otherwise."""
    def number(v: Any) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    if isinstance(default, bool):
        ok, expected = isinstance(value, bool), "true or false"
    elif isinstance(default, int):
        ok, expected = isinstance(value, int) and not isinstance(value, bool), "an integer"
    elif isinstance(default, float):
        ok, expected = number(value), "a number"
        value = float(value) if ok else value
    elif isinstance(default, str):
        ok, expected = isinstance(value, str), "a string"
    elif isinstance(default, tuple):
        ok = isinstance(value, (list, tuple)) and all(number(v) for v in value)
        expected = "an array of numbers"
        value = tuple(float(v) for v in value) if ok else value
    else:  # pragma: no cover - every field type of the package is handled above
        ok, expected = False, "a supported value"
    if not ok:
        raise ConfigError(f"{path}: expected {expected}, got {value!r}")
    return value


def check_fields(obj: Any, prefix: str) -> None:
    """Checks every field of the dataclass instance ``obj`` but its nested dataclasses: the
    kind of its default, and the interval of :func:`bounded` / the names of :func:`one_of`.
    Errors are :class:`ConfigError` naming ``prefix + name`` in the core's wording."""
    for f in fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value):
            continue
        path = f"{prefix}{f.name}"
        _checked_kind(path, f.default, value)
        if "bounds" in f.metadata:
            lo, hi, lo_open = f.metadata["bounds"]
            inside = math.isfinite(value) and (value > lo if lo_open else value >= lo)
            if not (inside and value <= hi):
                interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
                raise ConfigError(f"{path}: value {value!r} is outside {interval}")
        if "choices" in f.metadata and value not in f.metadata["choices"]:
            names = ", ".join(f.metadata["choices"])
            raise ConfigError(f"{path}: {value!r} is not one of {names}")


def build_dataclass(
    cls: type, data: Mapping[str, Any], prefix: str, exclude: frozenset[str] = frozenset()
) -> Any:
    """An instance of a frozen dataclass of the package other than the controller's
    configuration (which the core converts, :func:`config_from_dict`), e.g. the runner's, from
    a TOML-like mapping: absent keys keep their defaults, nested dataclasses come from tables,
    values are type-checked against the defaults (bool, int, float, str, tuple of numbers).
    Fields in ``exclude`` cannot be set. Errors are :class:`ConfigError` naming the key as
    ``prefix + key`` (``prefix`` ends with a dot when not empty). The result is not validated
    (:func:`check_fields` checks the bounds)."""
    known = {f.name: f for f in fields(cls) if f.name not in exclude}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if key not in known:
            raise ConfigError(f"{path}: unknown key (expected one of {', '.join(sorted(known))})")
        default = getattr(cls(), key)
        if dataclasses.is_dataclass(default):
            if not isinstance(value, Mapping):
                raise ConfigError(f"{path}: expected a table, got {type(value).__name__}")
            kwargs[key] = build_dataclass(type(default), value, f"{path}.")
        else:
            kwargs[key] = _checked_kind(path, default, value)
    return cls(**kwargs)


def config_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> ControllerConfig:
    """Builds and validates a :class:`ControllerConfig` from a nested mapping (a TOML file's
    tables); errors are :class:`ConfigError` prefixed with ``source``.

    Angles in the ``safety`` table may be given in degrees with a ``_deg`` suffix
    (``theta_thr_deg = 60``), which is converted to radians.
    """
    data = dict(data)
    safety = data.get("safety")
    if isinstance(safety, Mapping):
        safety = dict(safety)
        for key in list(safety):
            if key.endswith("_deg"):
                base = key[: -len("_deg")]
                value = safety.pop(key)
                if not isinstance(value, (int, float)) or isinstance(value, bool):
                    raise ConfigError(f"{source}: safety.{key}: expected a number, got {value!r}")
                safety[base] = math.radians(value)
        data["safety"] = safety
    try:
        return ControllerConfig.from_dict(data)
    except ConfigError as e:
        raise ConfigError(f"{source}: {e}") from None


def read_toml_file(
    path: str | os.PathLike[str], kind: str = "configuration", error: type[Exception] = ConfigError
) -> dict[str, Any]:
    """The tables of a TOML file; ``error`` (naming the file) when it is missing or malformed.
    ``kind`` names the file in the message ("no such <kind> file")."""
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        raise error(f"{os.fspath(path)}: no such {kind} file") from None
    except tomllib.TOMLDecodeError as e:
        raise error(f"{os.fspath(path)}: not valid TOML ({e})") from None


def load_config(path: str | os.PathLike[str]) -> ControllerConfig:
    """Reads a TOML configuration file; missing keys keep their documented defaults."""
    return config_from_dict(read_toml_file(path), source=os.fspath(path))
