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
import math
import os
import sys
from dataclasses import dataclass, field, fields
from typing import Any, Callable, Mapping, TypeVar

from . import _core
from .errors import ConfigError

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


def _d(table: str, key: str) -> Any:
    """The core's default of ``table.key`` (arrays as tuples)."""
    return _SCHEMA[table][key]["default"]


def _t(table: str, key: str) -> Any:
    """A dataclass field whose default (an immutable tuple) is the core's."""
    value = _d(table, key)
    return field(default_factory=lambda: value)


_C = TypeVar("_C")


def _documented(table: str) -> Callable[[type[_C]], type[_C]]:
    """Appends the keys of ``table`` with unit and doc from the core's schema to the class
    docstring (the doc strings live in the core only)."""

    def wrap(cls: type[_C]) -> type[_C]:
        lines = [(cls.__doc__ or "").rstrip(), "", "Attributes:"]
        for key, spec in _SCHEMA[table].items():
            unit = f", {spec['unit']}" if spec["unit"] not in ("", "-") else ""
            lines.append(f"    {key}: {spec['doc']}{unit}.")
        cls.__doc__ = "\n".join(lines)
        return cls

    return wrap


def _check(table: str, section: Any) -> None:
    """Validates one table by the core (the other tables at their defaults)."""
    _core.normalize_config({table: _to_plain(dataclasses.asdict(section))})


@_documented("contact")
@dataclass(frozen=True)
class ContactConfig:
    """Contact probability fusion, paper eq. 3-6 (Table II).

    ``P(c) = k_pos P_pos + k_force P_force`` with ``P_pos`` falling with the signed distance of
    the foot to the support plane and ``P_force`` rising with the force reading.
    """

    k_pos: float = _d("contact", "k_pos")
    k_force: float = _d("contact", "k_force")
    sigma_pos: float = _d("contact", "sigma_pos")
    p_mid: float = _d("contact", "p_mid")
    sigma_force: float = _d("contact", "sigma_force")
    f_mid: float = _d("contact", "f_mid")
    force_scale: float = _d("contact", "force_scale")
    on_threshold: float = _d("contact", "on_threshold")
    off_threshold: float = _d("contact", "off_threshold")

    def validate(self) -> ContactConfig:
        """Checks the table by the core; returns self. Raises ConfigError naming the key."""
        _check("contact", self)
        return self


@_documented("safety")
@dataclass(frozen=True)
class SafetyConfig:
    """Terrain-informed control barrier functions, paper Sec. IV (Table I)."""

    global_cbf: bool = _d("safety", "global_cbf")
    local_cbf: bool = _d("safety", "local_cbf")
    h_thr: float = _d("safety", "h_thr")
    l_min: float = _d("safety", "l_min")
    l_max: float = _d("safety", "l_max")
    theta_thr: float = _d("safety", "theta_thr")
    gamma: float = _d("safety", "gamma")
    delta_pitch: float = _d("safety", "delta_pitch")
    delta_roll: float = _d("safety", "delta_roll")
    alpha_global: float = _d("safety", "alpha_global")
    alpha_local: float = _d("safety", "alpha_local")
    corridor_half_width: float = _d("safety", "corridor_half_width")
    preset: str = _d("safety", "preset")

    def validate(self) -> SafetyConfig:
        """Checks the table by the core; returns self. Raises ConfigError naming the key."""
        _check("safety", self)
        return self


@_documented("mpc")
@dataclass(frozen=True)
class MpcConfig:
    """Convex single-rigid-body MPC over ground reaction forces (paper eq. MPC).

    ``execution`` and ``latency_ticks``: docs/async_mpc.md; for ``latency_ticks`` see also
    :func:`proprio_safe.controller.latency_ticks_for`.
    """

    horizon: int = _d("mpc", "horizon")
    dt: float = _d("mpc", "dt")
    q_weights: tuple[float, ...] = _t("mpc", "q_weights")
    r_weight: float = _d("mpc", "r_weight")
    mu: float = _d("mpc", "mu")
    f_min: float = _d("mpc", "f_min")
    f_max: float = _d("mpc", "f_max")
    slack_linear: float = _d("mpc", "slack_linear")
    slack_quadratic: float = _d("mpc", "slack_quadratic")
    tol: float = _d("mpc", "tol")
    max_iter: int = _d("mpc", "max_iter")
    solve_every_ticks: int = _d("mpc", "solve_every_ticks")
    execution: str = _d("mpc", "execution")
    latency_ticks: int | None = _d("mpc", "latency_ticks")

    def validate(self) -> MpcConfig:
        """Checks the table by the core; returns self. Raises ConfigError naming the key."""
        _check("mpc", self)
        return self


@_documented("gait")
@dataclass(frozen=True)
class GaitConfig:
    """Gait timing (period and stance fraction per gait)."""

    trot_period: float = _d("gait", "trot_period")
    trot_duty: float = _d("gait", "trot_duty")
    walk_period: float = _d("gait", "walk_period")
    walk_duty: float = _d("gait", "walk_duty")
    pace_period: float = _d("gait", "pace_period")
    pace_duty: float = _d("gait", "pace_duty")
    bound_period: float = _d("gait", "bound_period")
    bound_duty: float = _d("gait", "bound_duty")

    def validate(self) -> GaitConfig:
        """Checks the table by the core; returns self. Raises ConfigError naming the key."""
        _check("gait", self)
        return self


@_documented("swing")
@dataclass(frozen=True)
class SwingConfig:
    """Footsteps and swing-leg control."""

    apex_height: float = _d("swing", "apex_height")
    clearance: float = _d("swing", "clearance")
    raibert_gain: float = _d("swing", "raibert_gain")
    foothold_clamp: float = _d("swing", "foothold_clamp")
    kp: float = _d("swing", "kp")
    kd: float = _d("swing", "kd")
    joint_kd: float = _d("swing", "joint_kd")

    def validate(self) -> SwingConfig:
        """Checks the table by the core; returns self. Raises ConfigError naming the key."""
        _check("swing", self)
        return self


@_documented("estimator")
@dataclass(frozen=True)
class EstimatorConfig:
    """State and terrain estimation (paper Sec. III)."""

    mode: str = _d("estimator", "mode")
    map_method: str = _d("estimator", "map_method")
    resolution: float = _d("estimator", "resolution")
    map_size: float = _d("estimator", "map_size")
    foot_radius: float = _d("estimator", "foot_radius")
    foot_compliance: float = _d("estimator", "foot_compliance")
    touchdown_ramp_s: float = _d("estimator", "touchdown_ramp_s")

    def validate(self) -> EstimatorConfig:
        """Checks the table by the core; returns self. Raises ConfigError naming the key."""
        _check("estimator", self)
        return self


#: The tables of the tree and their dataclasses, in the schema's order.
SECTIONS: Mapping[str, type] = {
    "contact": ContactConfig,
    "safety": SafetyConfig,
    "mpc": MpcConfig,
    "gait": GaitConfig,
    "swing": SwingConfig,
    "estimator": EstimatorConfig,
}


@_documented("")
@dataclass(frozen=True)
class ControllerConfig:
    """Everything the :class:`proprio_safe.Controller` needs: the top-level keys below and the
    tables ``contact``, ``safety``, ``mpc``, ``gait``, ``swing`` and ``estimator``."""

    state_source: str = _d("", "state_source")
    mass: float = _d("", "mass")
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


def build_dataclass(
    cls: type, data: Mapping[str, Any], prefix: str, exclude: frozenset[str] = frozenset()
) -> Any:
    """An instance of a frozen dataclass of the package other than the controller's
    configuration (which the core converts, :func:`config_from_dict`), e.g. the runner's, from
    a TOML-like mapping: absent keys keep
    their defaults, nested dataclasses come from tables, values are type-checked against the
    defaults (bool, int, float, str, tuple of numbers). Fields in ``exclude`` cannot be set.
    Errors are :class:`ConfigError` naming the key as ``prefix + key`` (``prefix`` ends with a
    dot when not empty). The result is not validated."""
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
        elif isinstance(default, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{path}: expected true or false, got {value!r}")
            kwargs[key] = value
        elif isinstance(default, int) and not isinstance(default, bool):
            if not isinstance(value, int) or isinstance(value, bool):
                raise ConfigError(f"{path}: expected an integer, got {value!r}")
            kwargs[key] = value
        elif isinstance(default, float):
            if not isinstance(value, (int, float)) or isinstance(value, bool):
                raise ConfigError(f"{path}: expected a number, got {value!r}")
            kwargs[key] = float(value)
        elif isinstance(default, str):
            if not isinstance(value, str):
                raise ConfigError(f"{path}: expected a string, got {value!r}")
            kwargs[key] = value
        elif isinstance(default, tuple):
            if not isinstance(value, list) or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
            ):
                raise ConfigError(f"{path}: expected an array of numbers, got {value!r}")
            kwargs[key] = tuple(float(v) for v in value)
        else:  # pragma: no cover - every field type is handled above
            raise ConfigError(f"{path}: unsupported field type")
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
