"""Typed configuration of the controller and estimator, with the paper's tables as defaults.

Every parameter has a unit in its docstring. A configuration is a tree of frozen dataclasses;
:func:`load_config` reads a TOML file whose tables mirror the tree (``[contact]``, ``[safety]``,
``[mpc]``, ...), and :meth:`ControllerConfig.to_dict` gives the nested dict the Rust core takes.
Unknown keys, wrong types and out-of-range values raise :class:`ConfigError` naming the key.

Sources of the defaults:
- Table I of the paper (safety): h_thr, l_min, l_max, theta_thr, gamma, delta_phi/psi, alphas.
- Table II of the paper (contact): k_pos, k_force, sigma_pos, P_mid, sigma_force, F_mid.
- The MPC, gait and swing numbers follow a parameter set known to trot a Go1 in MuJoCo
  (horizon one gait period, composite inertia, f_max about 1.2 m g).
"""

from __future__ import annotations

import dataclasses
import math
import os
import sys
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib


class ConfigError(ValueError):
    """A configuration value was unknown, of the wrong type or out of range."""


def _check_range(key: str, value: float, lo: float, hi: float, *, lo_open: bool = False) -> None:
    ok = (value > lo if lo_open else value >= lo) and value <= hi
    if not (ok and math.isfinite(value)):
        bracket = "(" if lo_open else "["
        raise ConfigError(f"{key}: value {value!r} is outside {bracket}{lo}, {hi}]")


@dataclass(frozen=True)
class ContactConfig:
    """Contact probability fusion, paper eq. 3-6 (Table II).

    ``P(c) = k_pos P_pos + k_force P_force`` with ``P_pos`` falling with the signed distance of
    the foot to the support plane and ``P_force`` rising with the force reading.

    Attributes:
        k_pos: weight of the distance term (-); ``k_pos + k_force = 1``.
        k_force: weight of the force term (-).
        sigma_pos: slope of the distance sigmoid, 1/cm. The distance is the signed distance
            of the bottom of the foot sphere to the support plane, in cm: with metres, Table II's
            1.28 would make P_pos flat over any realistic foot height.
        p_mid: midpoint of the distance sigmoid, cm.
        sigma_force: slope of the force sigmoid, 1/sensor unit (after ``force_scale``).
        f_mid: midpoint of the force sigmoid, sensor units (N with the default scale).
        force_scale: multiplies the raw foot-force reading before the sigmoid (-).
        on_threshold: P(c) at or above which a contact begins (-); needs force.
        off_threshold: P(c) below which a contact ends (-); a foot on the plane whose force
            reading drops (pseudo-contact) stays in contact.
    """

    k_pos: float = 0.40
    k_force: float = 0.60
    sigma_pos: float = 1.28
    p_mid: float = 0.01
    sigma_force: float = 0.78
    f_mid: float = 5.0
    force_scale: float = 1.0
    on_threshold: float = 0.5
    off_threshold: float = 0.12

    def validate(self, prefix: str = "contact") -> None:
        _check_range(f"{prefix}.k_pos", self.k_pos, 0.0, 1.0)
        _check_range(f"{prefix}.k_force", self.k_force, 0.0, 1.0)
        if abs(self.k_pos + self.k_force - 1.0) > 1e-9:
            raise ConfigError(
                f"{prefix}.k_pos + {prefix}.k_force: {self.k_pos + self.k_force!r} must equal 1"
            )
        _check_range(f"{prefix}.sigma_pos", self.sigma_pos, 0.0, 1e6, lo_open=True)
        _check_range(f"{prefix}.sigma_force", self.sigma_force, 0.0, 1e6, lo_open=True)
        _check_range(f"{prefix}.p_mid", self.p_mid, -100.0, 100.0)
        _check_range(f"{prefix}.f_mid", self.f_mid, -1e4, 1e4)
        _check_range(f"{prefix}.force_scale", self.force_scale, 0.0, 1e6, lo_open=True)
        _check_range(f"{prefix}.on_threshold", self.on_threshold, 0.0, 1.0, lo_open=True)
        _check_range(f"{prefix}.off_threshold", self.off_threshold, 0.0, self.on_threshold)


@dataclass(frozen=True)
class SafetyConfig:
    """Terrain-informed control barrier functions, paper Sec. IV (Table I).

    Attributes:
        global_cbf: enable the global (hazard) CBF rows.
        local_cbf: enable the local (pitch/roll) CBF rows.
        h_thr: height difference that marks a hazard, m.
        l_min: minimum horizontal hazard search distance, m.
        l_max: maximum horizontal hazard search distance, m.
        theta_thr: maximum traversable slope, rad (Table I: 60 deg).
        gamma: safety margin of the global safe set, m.
        delta_pitch: pitch tolerance around the slope (paper Delta phi), rad (10 deg).
        delta_roll: roll tolerance around the slope (paper Delta psi), rad (10 deg).
        alpha_global: class-K gain of the global CBF, 1/s.
        alpha_local: class-K gain of the local CBFs, 1/s.
        corridor_half_width: half-width of the hazard search corridor around the commanded
            direction, m.
        preset: ``"paper"``: the hazard threshold is ``h_thr`` (Table I, reproduces the paper's
            experiment); ``"measured"``: the threshold derived from this controller's measured
            step-down capability (docs/step_capability.md), ``h_thr`` unused.
    """

    global_cbf: bool = True
    local_cbf: bool = True
    h_thr: float = 0.5
    l_min: float = 0.5
    l_max: float = 1.2
    theta_thr: float = math.radians(60.0)
    gamma: float = 0.15
    delta_pitch: float = math.radians(10.0)
    delta_roll: float = math.radians(10.0)
    alpha_global: float = 1.5
    alpha_local: float = 0.5
    corridor_half_width: float = 0.15
    preset: str = "paper"

    def validate(self, prefix: str = "safety") -> None:
        if self.preset not in ("paper", "measured"):
            raise ConfigError(
                f"{prefix}.preset: {self.preset!r} is not one of 'paper', 'measured'"
            )
        _check_range(f"{prefix}.h_thr", self.h_thr, 0.0, 10.0, lo_open=True)
        _check_range(f"{prefix}.l_min", self.l_min, 0.0, 10.0)
        _check_range(f"{prefix}.l_max", self.l_max, self.l_min, 20.0, lo_open=True)
        _check_range(f"{prefix}.theta_thr", self.theta_thr, 0.0, math.pi / 2, lo_open=True)
        _check_range(f"{prefix}.gamma", self.gamma, 0.0, 5.0)
        _check_range(f"{prefix}.delta_pitch", self.delta_pitch, 0.0, math.pi / 2, lo_open=True)
        _check_range(f"{prefix}.delta_roll", self.delta_roll, 0.0, math.pi / 2, lo_open=True)
        _check_range(f"{prefix}.alpha_global", self.alpha_global, 0.0, 1e3, lo_open=True)
        _check_range(f"{prefix}.alpha_local", self.alpha_local, 0.0, 1e3, lo_open=True)
        _check_range(f"{prefix}.corridor_half_width", self.corridor_half_width, 0.0, 2.0)


def _tuple_field(default: tuple[float, ...]) -> Any:
    return field(default_factory=lambda: default)


@dataclass(frozen=True)
class MpcConfig:
    """Convex single-rigid-body MPC over ground reaction forces (paper eq. MPC).

    Attributes:
        horizon: number of prediction steps N (-).
        dt: MPC step, s; horizon * dt should be about one gait period.
        q_weights: state weights (roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz), SI units^-2.
        r_weight: force weight, 1/N^2.
        mu: friction coefficient used in the pyramid, in the support-plane frame (-).
        f_min: minimum normal force of a stance foot, N.
        f_max: maximum normal force of a stance foot, N.
        slack_linear: linear penalty of CBF slack (relaxation), per unit slack.
        slack_quadratic: quadratic penalty of CBF slack.
        tol: solver tolerance (gap and feasibility), -.
        max_iter: solver iteration limit (-).
        solve_every_ticks: control ticks (0.002 s) between re-solves, besides the re-solve at
            every contact switch; at most dt / 0.002.
        execution: ``"sync"`` (solve inline in the tick, the default) or ``"async"`` (solve on
            a solver thread owned by the controller; the tick only hands problems over and
            applies the newest solution's force plan at the horizon step of its age).
        latency_ticks: control ticks d from the tick a problem is built at to the first tick
            applying its solution, or None. ``"sync"``: the inline solution is held back d
            ticks (None = 0). ``"async"``: tick k + d waits for the solution of tick k, which
            makes simulations bit-reproducible; None = real time (never wait; the onboard
            runner's mode). At most ``round(dt / 0.002) * horizon``; see
            :func:`proprio_safe.controller.latency_ticks_for`.
    """

    horizon: int = 10
    dt: float = 0.034
    q_weights: tuple[float, ...] = _tuple_field(
        (50.0, 50.0, 50.0, 50.0, 50.0, 200.0, 1.0, 1.0, 10.0, 10.0, 20.0, 10.0)
    )
    r_weight: float = 1e-5
    mu: float = 0.5
    f_min: float = 0.0
    f_max: float = 150.0
    slack_linear: float = 1e5
    slack_quadratic: float = 1e6
    tol: float = 1e-7
    max_iter: int = 100
    solve_every_ticks: int = 8
    execution: str = "sync"
    latency_ticks: int | None = None

    def validate(self, prefix: str = "mpc") -> None:
        if not isinstance(self.horizon, int) or not 1 <= self.horizon <= 50:
            raise ConfigError(f"{prefix}.horizon: {self.horizon!r} is not an integer in [1, 50]")
        _check_range(f"{prefix}.dt", self.dt, 0.002, 0.2)
        if len(self.q_weights) != 12:
            raise ConfigError(f"{prefix}.q_weights: got {len(self.q_weights)} values, expected 12")
        for i, w in enumerate(self.q_weights):
            _check_range(f"{prefix}.q_weights[{i}]", w, 0.0, 1e8)
        _check_range(f"{prefix}.r_weight", self.r_weight, 0.0, 1e3, lo_open=True)
        _check_range(f"{prefix}.mu", self.mu, 0.0, 3.0, lo_open=True)
        _check_range(f"{prefix}.f_min", self.f_min, 0.0, 1e4)
        _check_range(f"{prefix}.f_max", self.f_max, self.f_min, 1e4, lo_open=True)
        _check_range(f"{prefix}.slack_linear", self.slack_linear, 0.0, 1e12)
        _check_range(f"{prefix}.slack_quadratic", self.slack_quadratic, 0.0, 1e12)
        _check_range(f"{prefix}.tol", self.tol, 1e-12, 1e-2)
        if not isinstance(self.max_iter, int) or self.max_iter < 1:
            raise ConfigError(f"{prefix}.max_iter: {self.max_iter!r} is not a positive integer")
        per_step = round(self.dt / 0.002)
        every = self.solve_every_ticks
        if not isinstance(every, int) or not 1 <= every <= per_step:
            raise ConfigError(
                f"{prefix}.solve_every_ticks: {self.solve_every_ticks!r} is not an integer "
                f"in [1, {per_step}]"
            )
        if self.execution not in ("sync", "async"):
            raise ConfigError(
                f"{prefix}.execution: {self.execution!r} is not one of 'sync', 'async'"
            )
        d = self.latency_ticks
        if d is not None:
            max_d = per_step * self.horizon
            if isinstance(d, bool) or not isinstance(d, int) or not 0 <= d <= max_d:
                raise ConfigError(
                    f"{prefix}.latency_ticks: {d!r} is not None or an integer in [0, {max_d}]"
                )


@dataclass(frozen=True)
class GaitConfig:
    """Gait timing.

    Attributes:
        trot_period: trot cycle, s. trot_duty: stance fraction of the trot (-).
        walk_period: crawl (4-beat walk) cycle, s. walk_duty: its stance fraction (-).
        pace_period / pace_duty, bound_period / bound_duty: likewise (pace 0.24 s / 0.6:
            at 0.34 s / 0.5 the one-side support rolls the body over before the MPC catches it).
    """

    trot_period: float = 0.34
    trot_duty: float = 0.5
    walk_period: float = 0.6
    walk_duty: float = 0.75
    pace_period: float = 0.24
    pace_duty: float = 0.6
    bound_period: float = 0.3
    bound_duty: float = 0.5

    def validate(self, prefix: str = "gait") -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name.endswith("period"):
                _check_range(f"{prefix}.{f.name}", value, 0.1, 2.0)
            else:
                _check_range(f"{prefix}.{f.name}", value, 0.2, 0.95)


@dataclass(frozen=True)
class SwingConfig:
    """Footsteps and swing-leg control.

    Attributes:
        apex_height: swing apex above max(lift-off, touchdown) height, m.
        raibert_gain: velocity feedback gain of the foothold, s.
        foothold_clamp: maximum foothold offset from the hip's nominal point, m.
        kp: Cartesian swing stiffness, N/m. kd: Cartesian swing damping, N s/m.
        joint_kd: joint damping toward the swing joint velocity, N m s/rad.
    """

    apex_height: float = 0.08
    raibert_gain: float = 0.1
    foothold_clamp: float = 0.2
    kp: float = 1500.0
    kd: float = 30.0
    joint_kd: float = 1.0

    def validate(self, prefix: str = "swing") -> None:
        _check_range(f"{prefix}.apex_height", self.apex_height, 0.0, 0.25)
        _check_range(f"{prefix}.raibert_gain", self.raibert_gain, 0.0, 2.0)
        _check_range(f"{prefix}.foothold_clamp", self.foothold_clamp, 0.0, 0.4)
        _check_range(f"{prefix}.kp", self.kp, 0.0, 1e5)
        _check_range(f"{prefix}.kd", self.kd, 0.0, 1e4)
        _check_range(f"{prefix}.joint_kd", self.joint_kd, 0.0, 20.0)


@dataclass(frozen=True)
class EstimatorConfig:
    """State and terrain estimation (paper Sec. III).

    Attributes:
        mode: ``"coupled"`` (foot heights from the support plane, paper) or ``"decoupled"``
            (flat-ground foot heights).
        map_method: ``"fusion"`` (paper Algorithm 1), ``"point"`` (point updating baseline) or
            ``"local-slope"`` (local slope approximation baseline).
        resolution: map cell size, m.
        map_size: side of the square map window that follows the robot, m.
        foot_radius: foot sphere radius, m (map heights are foot centre minus this).
        foot_compliance: compression of a loaded foot per newton of normal force, m/N; the
            estimator measures the leg to the undeformed foot. Default 0 (rigid); the project's
            MuJoCo Go1 measures 2.4e-5 (~3 mm over 0-130 N), menagerie's softened feet 1.0e-4.
            2.4e-5 cuts the height drift at 1 m/s on flat ground (8.3 to 0.7 cm in 6 s) but
            raises the world-frame platform error on ``paper_slopes`` (0.7 to 1.8 cm).
        touchdown_ramp_s: time over which a new stance's horizontal leg odometry is ramped in,
            s (a landing foot slides for ~30 ms before it sticks); 0 trusts it at once.
    """

    mode: str = "coupled"
    map_method: str = "fusion"
    resolution: float = 0.05
    map_size: float = 8.0
    foot_radius: float = 0.02
    foot_compliance: float = 0.0
    touchdown_ramp_s: float = 0.03

    def validate(self, prefix: str = "estimator") -> None:
        if self.mode not in ("coupled", "decoupled"):
            raise ConfigError(f"{prefix}.mode: {self.mode!r} is not one of 'coupled', 'decoupled'")
        if self.map_method not in ("fusion", "point", "local-slope"):
            raise ConfigError(
                f"{prefix}.map_method: {self.map_method!r} is not one of "
                "'fusion', 'point', 'local-slope'"
            )
        _check_range(f"{prefix}.resolution", self.resolution, 0.01, 0.5)
        _check_range(f"{prefix}.map_size", self.map_size, 2.0, 50.0)
        _check_range(f"{prefix}.foot_radius", self.foot_radius, 0.0, 0.1)
        _check_range(f"{prefix}.foot_compliance", self.foot_compliance, 0.0, 1e-2)
        _check_range(f"{prefix}.touchdown_ramp_s", self.touchdown_ramp_s, 0.0, 1.0)


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the :class:`proprio_safe.Controller` needs.

    Attributes:
        state_source: ``"estimate"`` (the estimator, no ground truth) or ``"truth"`` (a base
            state supplied by the caller each tick, e.g. the simulator's ground truth).
        mass: whole-robot mass used by the MPC, kg (None: computed from the Go1 link data).
        contact, safety, mpc, gait, swing, estimator: the sub-configurations.
    """

    state_source: str = "estimate"
    mass: float | None = None
    contact: ContactConfig = field(default_factory=ContactConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    mpc: MpcConfig = field(default_factory=MpcConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    swing: SwingConfig = field(default_factory=SwingConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)

    def validate(self) -> ControllerConfig:
        """Checks every value; returns self. Raises :class:`ConfigError` naming the key."""
        if self.state_source not in ("estimate", "truth"):
            raise ConfigError(
                f"state_source: {self.state_source!r} is not one of 'estimate', 'truth'"
            )
        if self.mass is not None:
            _check_range("mass", self.mass, 1.0, 100.0)
        for name in ("contact", "safety", "mpc", "gait", "swing", "estimator"):
            getattr(self, name).validate(name)
        return self

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict (tuples become lists), the form the Rust core takes."""
        return _to_plain(dataclasses.asdict(self))

    def replace(self, **changes: Any) -> ControllerConfig:
        """A copy with top-level fields replaced (sub-configs replaced whole)."""
        return dataclasses.replace(self, **changes).validate()


def _to_plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _to_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_plain(v) for v in value]
    return value


# Fields whose default None means "not set" (TOML cannot write None: leave the key out).
_OPTIONAL_KEYS = frozenset({"mass", "latency_ticks"})


def build_dataclass(
    cls: type, data: Mapping[str, Any], prefix: str, exclude: frozenset[str] = frozenset()
) -> Any:
    """An instance of the frozen dataclass ``cls`` from a TOML-like mapping: absent keys keep
    their defaults, nested dataclasses come from tables, values are type-checked against the
    defaults (bool, int, float, str, tuple of numbers). Fields in ``exclude`` cannot be set.
    Errors are :class:`ConfigError` naming the key as ``prefix + key`` (``prefix`` ends with a
    dot when not empty). The result is not validated."""
    known = {f.name: f for f in fields(cls) if f.name not in exclude}
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}{key}"
        if value is None and key in _OPTIONAL_KEYS:
            continue  # None keeps the default (computed mass, no latency)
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
        elif default is None and key == "latency_ticks":
            if not isinstance(value, int) or isinstance(value, bool):
                raise ConfigError(f"{path}: expected an integer, got {value!r}")
            kwargs[key] = value
        elif isinstance(default, float) or (default is None and key == "mass"):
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
    """Builds and validates a :class:`ControllerConfig` from a nested mapping.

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
        return build_dataclass(ControllerConfig, data, "").validate()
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
