"""Sensor models of a Go1's proprioception: noise, biases, foot-force scale and pseudo-contacts.

:class:`SensorModel` turns exact MuJoCo readings into what a Go1 ``LowState`` would carry. All
randomness comes from one seeded :class:`numpy.random.Generator`, so a run is a function of its
seed.

Pseudo-contacts (paper Sec. III-B): the foot touches the ground, but the force reading stays below
the contact-detection threshold. Two ways to make them, usable together:

- random: when a foot's true normal force rises above ``stance_force_threshold_n`` (a new stance
  segment), with probability ``pseudo_contact_prob`` a window opens after a delay drawn uniformly
  from ``pseudo_contact_delay_s`` and lasts a duration drawn uniformly from
  ``pseudo_contact_duration_s``;
- explicit: ``pseudo_contact_windows`` lists ``(leg, t_start_s, t_end_s)`` in simulation time.

Inside a window the reading becomes ``min(pseudo_contact_gain * reading, pseudo_contact_ceiling)``,
so it is below the ceiling (2 units by default, under the paper's F_mid = 5 of Table II) whatever
the true force.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from .. import _core
from ..config import read_toml_file
from ..errors import ConfigError
from ..lowlevel import NUM_LEGS, NUM_MOTORS, LowState
from .faults import FaultInjector, SensorFaults

#: Layout of the raw reading vector the simulator hands to :meth:`SensorModel.observe`.
RAW_QUAT = slice(0, 4)
RAW_GYRO = slice(4, 7)
RAW_ACC = slice(7, 10)
RAW_Q = slice(10, 22)
RAW_DQ = slice(22, 34)
RAW_FOOT = slice(34, 38)
RAW_SIZE = 38

# The per-tick standard-normal draw: gyro (3), accelerometer (3), q, dq, tau_est (12 each),
# foot force (4).
_N_SIZE = 46
# Ticks whose draws are taken at once when nothing else draws from the stream between ticks
# (no orientation noise, no random pseudo-contacts): numpy fills an array value by value from
# the same stream, so the values are those of one draw per tick.
_BLOCK_TICKS = 256

# Layout of the one buffer a LowState's arrays are views of (``_core.SensorReadings.fill``):
# quaternion, then the noisy readings in the order of the draw above.
_S_QUAT = slice(0, 4)
_S_GYRO, _S_ACC = slice(4, 7), slice(7, 10)
_S_Q, _S_DQ = slice(10, 22), slice(22, 34)
_S_TAU, _S_FOOT = slice(34, 46), slice(46, 50)
# SensorModel.observe builds each LowState with positional arguments in this order.
_LOWSTATE_FIELDS = ("quaternion", "gyroscope", "accelerometer", "q", "dq", "tau_est",
                    "foot_force", "tick", "wireless_remote")
if tuple(f.name for f in fields(LowState)) != _LOWSTATE_FIELDS:  # pragma: no cover
    raise ImportError(f"LowState fields are not {_LOWSTATE_FIELDS}: update SensorModel.observe")


def _check_nonneg(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
        raise ConfigError(f"SensorConfig.{name}: {value!r} (expected a finite number >= 0)")


def _check_interval(name: str, value: Sequence[float]) -> None:
    if len(value) != 2:
        raise ConfigError(f"SensorConfig.{name}: {value!r} (expected (low, high))")
    lo, hi = value
    _check_nonneg(f"{name}[0]", lo)
    _check_nonneg(f"{name}[1]", hi)
    if hi < lo:
        raise ConfigError(f"SensorConfig.{name}: {value!r} (expected low <= high)")


@dataclass(frozen=True)
class SensorConfig:
    """Noise and sensor-model parameters, SI units; defaults describe a healthy Go1.

    Attributes:
        gyro_noise_std: white noise on each gyro axis, rad/s (MEMS IMU class, 0.005).
        gyro_bias_std: std of a constant per-episode gyro bias drawn at reset, rad/s (0.002,
            ~0.1 deg/s: the turn-on bias of a consumer MEMS gyro, assumed; docs/sensors.md).
        accel_noise_std: white noise on each accelerometer axis, m/s^2.
        accel_bias_std: std of a constant per-episode accelerometer bias, m/s^2 (0.02, ~2 mg:
            the same IMU class, assumed). The faults add a slow random walk to both biases.
        orientation_noise_std: small-angle white noise on the IMU quaternion, rad per axis
            (0: the onboard filter's output is taken as exact).
        joint_pos_noise_std: encoder noise, rad.
        joint_vel_noise_std: joint velocity noise, rad/s.
        tau_est_noise_std: noise on the torque estimate (from motor current), N m.
        foot_force_scale: foot-force sensor units per newton of normal force. The Go1's foot
            airbag reads roughly in proportion to the normal force; 1 unit/N is used so readings
            are comparable with the paper's F_mid = 5 (Table II).
        foot_force_offset: constant added to every foot-force reading, units.
        foot_force_noise_std: white noise on the foot-force reading, units.
        stance_force_threshold_n: true normal force that starts a stance segment, N.
        pseudo_contact_prob: probability that a stance segment contains a pseudo-contact window.
        pseudo_contact_delay_s: (low, high) window start after stance onset, s.
        pseudo_contact_duration_s: (low, high) window length, s.
        pseudo_contact_windows: explicit windows ``(leg 0..3, t_start_s, t_end_s)``.
        pseudo_contact_gain: factor on the reading inside a window.
        pseudo_contact_ceiling: upper bound of the reading inside a window, units.
        faults: the faults of a real Go1 (:mod:`proprio_safe.sim.faults`), off by default;
            :meth:`realistic` turns them on.
    """

    gyro_noise_std: float = 0.005
    gyro_bias_std: float = 0.002
    accel_noise_std: float = 0.05
    accel_bias_std: float = 0.02
    orientation_noise_std: float = 0.0
    joint_pos_noise_std: float = 1e-4
    joint_vel_noise_std: float = 0.01
    tau_est_noise_std: float = 0.1
    foot_force_scale: float = 1.0
    foot_force_offset: float = 0.0
    foot_force_noise_std: float = 1.0
    stance_force_threshold_n: float = 1.0
    pseudo_contact_prob: float = 0.0
    pseudo_contact_delay_s: Tuple[float, float] = (0.0, 0.05)
    pseudo_contact_duration_s: Tuple[float, float] = (0.03, 0.10)
    pseudo_contact_windows: Tuple[Tuple[int, float, float], ...] = ()
    pseudo_contact_gain: float = 0.03
    pseudo_contact_ceiling: float = 2.0
    faults: SensorFaults = SensorFaults()

    def __post_init__(self) -> None:
        for name in ("gyro_noise_std", "gyro_bias_std", "accel_noise_std", "accel_bias_std",
                     "orientation_noise_std", "joint_pos_noise_std", "joint_vel_noise_std",
                     "tau_est_noise_std", "foot_force_scale", "foot_force_noise_std",
                     "stance_force_threshold_n", "pseudo_contact_gain", "pseudo_contact_ceiling"):
            _check_nonneg(name, getattr(self, name))
        if not (isinstance(self.foot_force_offset, (int, float))
                and math.isfinite(self.foot_force_offset)):
            raise ConfigError(
                f"SensorConfig.foot_force_offset: {self.foot_force_offset!r} (expected finite)"
            )
        p = self.pseudo_contact_prob
        if not (isinstance(p, (int, float)) and 0.0 <= p <= 1.0):
            raise ConfigError(f"SensorConfig.pseudo_contact_prob: {p!r} (expected 0 <= p <= 1)")
        _check_interval("pseudo_contact_delay_s", self.pseudo_contact_delay_s)
        _check_interval("pseudo_contact_duration_s", self.pseudo_contact_duration_s)
        for i, window in enumerate(self.pseudo_contact_windows):
            where = f"SensorConfig.pseudo_contact_windows[{i}]"
            if len(window) != 3:
                raise ConfigError(f"{where}: {window!r} (expected (leg, t_start_s, t_end_s))")
            leg, t0, t1 = window
            if not (isinstance(leg, (int, np.integer)) and 0 <= leg < NUM_LEGS):
                raise ConfigError(f"{where}: leg {leg!r} (expected 0..3, order FR FL RR RL)")
            if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
                raise ConfigError(f"{where}: ({t0!r}, {t1!r}) (expected finite t_start < t_end)")

    @classmethod
    def realistic(cls) -> SensorConfig:
        """The default noise plus every fault of a real Go1 (:meth:`SensorFaults.realistic`)."""
        return cls(faults=SensorFaults.realistic())

    @classmethod
    def from_dict(cls, table: dict[str, Any]) -> SensorConfig:
        """From a ``[sensors]`` TOML table: ``preset = "ideal" | "realistic"`` (default
        ``ideal``) is the starting point, other keys override its noise fields, and a
        ``faults`` subtable overrides the preset's fault magnitudes (keys of
        :class:`~proprio_safe.sim.faults.SensorFaults`).

        Raises:
            ConfigError: naming an unknown key or a bad value.
        """
        if not isinstance(table, dict):
            raise ConfigError(f"sensors: {table!r} (expected a table)")
        table = dict(table)
        base = sensor_preset(table.pop("preset", "ideal"))
        fault_table = table.pop("faults", None)
        known = {f.name for f in fields(cls)} - {"faults"}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ConfigError(f"sensors: unknown keys {unknown} (expected 'preset', 'faults' or "
                              f"some of {sorted(known)})")
        for key in ("pseudo_contact_delay_s", "pseudo_contact_duration_s"):
            if key in table and isinstance(table[key], list):
                table[key] = tuple(table[key])
        if "pseudo_contact_windows" in table:
            table["pseudo_contact_windows"] = tuple(tuple(w) for w in
                                                    table["pseudo_contact_windows"])
        faults = base.faults
        if fault_table is not None:
            if not isinstance(fault_table, dict):
                raise ConfigError(f"sensors.faults: {fault_table!r} (expected a table)")
            faults = SensorFaults.from_dict(fault_table, base=faults)
        return replace(base, faults=faults, **table)

    @classmethod
    def from_toml(cls, path: Union[str, os.PathLike]) -> SensorConfig:
        """From the ``[sensors]`` table of a TOML file (defaults when it has none).

        Raises:
            ConfigError: a malformed file or a bad key, naming the file and the key.
        """
        data = read_toml_file(path, "sensors")
        try:
            return cls.from_dict(data.get("sensors", {}))
        except ConfigError as e:
            raise ConfigError(f"{os.fspath(path)}: {e}") from None

    @classmethod
    def noiseless(cls) -> SensorConfig:
        """Exact readings: every noise and bias zero, no pseudo-contacts, 1 unit/N."""
        return cls(gyro_noise_std=0.0, gyro_bias_std=0.0, accel_noise_std=0.0,
                   accel_bias_std=0.0, joint_pos_noise_std=0.0, joint_vel_noise_std=0.0,
                   tau_est_noise_std=0.0, foot_force_noise_std=0.0)



SENSOR_PRESETS: Tuple[str, ...] = ("ideal", "realistic")
"""Names of :func:`sensor_preset`: ``ideal`` is the default noise model with no faults (the
paper's experiments), ``realistic`` adds every fault of a real Go1 (docs/sensors.md)."""


def sensor_preset(name: str) -> SensorConfig:
    """The sensor configuration named ``name`` (one of :data:`SENSOR_PRESETS`).

    Raises:
        ConfigError: for another name, naming the valid ones.
    """
    if name == "ideal":
        return SensorConfig()
    if name == "realistic":
        return SensorConfig.realistic()
    raise ConfigError(f"sensors: {name!r} (expected one of {', '.join(SENSOR_PRESETS)})")


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


class SensorModel:
    """Stateful sensor model: per-episode biases, stance tracking and pseudo-contact windows.

    :meth:`observe` runs every control tick: the noise is drawn into a preallocated buffer, the
    core (``_core.SensorReadings``) turns the exact readings, the biases and the draw into one
    fresh buffer, and each LowState's arrays are views of it (a LowState owns its data, so a
    kept state never changes).
    """

    def __init__(self, config: SensorConfig, seed: int) -> None:
        self.config = config
        c = config
        # one standard-normal draw per tick covers gyro, acc, q, dq, tau, foot (layout _N_*)
        self._std = np.concatenate([
            np.full(3, c.gyro_noise_std), np.full(3, c.accel_noise_std),
            np.full(NUM_MOTORS, c.joint_pos_noise_std), np.full(NUM_MOTORS, c.joint_vel_noise_std),
            np.full(NUM_MOTORS, c.tau_est_noise_std), np.full(NUM_LEGS, c.foot_force_noise_std),
        ])
        # one draw per tick, or blocks of _BLOCK_TICKS draws when no other draw interleaves
        self._block = c.orientation_noise_std == 0.0 and c.pseudo_contact_prob == 0.0
        self._noise = np.empty(_N_SIZE * (_BLOCK_TICKS if self._block else 1))
        self._noise_next = self._noise.size  # offset of the next tick's draw; at the end: draw
        self._readings = _core.SensorReadings(self._std, float(c.foot_force_scale),
                                              float(c.foot_force_offset))
        windows = np.array(c.pseudo_contact_windows, dtype=float).reshape(-1, 3)
        self._win_leg = windows[:, 0].astype(int)
        self._win_t0 = windows[:, 1]
        self._win_t1 = windows[:, 2]
        self._no_pseudo = c.pseudo_contact_prob == 0.0 and self._win_leg.size == 0
        self._never_pseudo = np.zeros(NUM_LEGS, dtype=bool)
        self.faults = FaultInjector(c.faults) if c.faults.active else None
        self.reset(seed)

    def reset(self, seed: int) -> None:
        """Restart the random stream from ``seed`` and draw new biases."""
        c = self.config
        self._rng = np.random.default_rng(seed)
        self._gyro_bias = self._rng.normal(0.0, 1.0, 3) * c.gyro_bias_std
        self._acc_bias = self._rng.normal(0.0, 1.0, 3) * c.accel_bias_std
        self._imu_bias = np.concatenate([self._gyro_bias, self._acc_bias])
        self._readings.set_imu_bias(self._imu_bias)
        self._noise_next = self._noise.size  # the old stream's draws are discarded
        self._in_stance = np.zeros(NUM_LEGS, dtype=bool)
        self._rand_t0 = np.full(NUM_LEGS, np.inf)
        self._rand_t1 = np.full(NUM_LEGS, -np.inf)
        self.pseudo_active = np.zeros(NUM_LEGS, dtype=bool)
        self._last_time: Optional[float] = None
        if self.faults is not None:
            # a stream of its own: turning faults on leaves the noise draws unchanged
            self.faults.reset(np.random.default_rng([seed, 1]))

    def _update_pseudo(self, normal_force: np.ndarray, time_s: float) -> np.ndarray:
        if self._no_pseudo:
            return self._never_pseudo  # never written to; readers copy it
        c = self.config
        stance = normal_force > c.stance_force_threshold_n
        onset = stance & ~self._in_stance
        self._in_stance = stance
        if c.pseudo_contact_prob > 0.0 and onset.any():
            u = self._rng.random(NUM_LEGS)
            delay = self._rng.uniform(*c.pseudo_contact_delay_s, NUM_LEGS)
            duration = self._rng.uniform(*c.pseudo_contact_duration_s, NUM_LEGS)
            new = onset & (u < c.pseudo_contact_prob)
            self._rand_t0 = np.where(new, time_s + delay, self._rand_t0)
            self._rand_t1 = np.where(new, time_s + delay + duration, self._rand_t1)
        active = (time_s >= self._rand_t0) & (time_s < self._rand_t1)
        if self._win_leg.size:
            on = (time_s >= self._win_t0) & (time_s < self._win_t1)
            active[self._win_leg[on]] = True
        return active

    def observe(self, raw: np.ndarray, applied_tau: np.ndarray, time_s: float,
                wireless_remote: bytes = bytes(40)) -> LowState:
        """A LowState from exact readings ``raw`` (layout ``RAW_*``; foot entries are normal
        forces in N), the applied torques (N m), the simulation time (s) and the remote bytes."""
        c = self.config
        noise, k = self._noise, self._noise_next
        if k == noise.size:
            self._rng.standard_normal(out=noise)
            k = 0
        self._noise_next = k + _N_SIZE
        # each reading is (exact + bias) + std * noise, in that order of operations
        out = self._readings.fill(raw, applied_tau, noise, k)
        if c.orientation_noise_std > 0.0:
            half = 0.5 * self._rng.standard_normal(3) * c.orientation_noise_std
            angle = float(np.linalg.norm(half))
            axis_part = half * (math.sin(angle) / angle) if angle > 0.0 else half
            out[_S_QUAT] = _quat_mul(raw[RAW_QUAT], np.concatenate([[math.cos(angle)], axis_part]))
        foot = out[_S_FOOT]
        if self._no_pseudo:
            self.pseudo_active = self._never_pseudo  # never written to; readers copy it
        else:
            self.pseudo_active = active = self._update_pseudo(raw[RAW_FOOT], time_s)
            if active.any():
                foot[active] = np.minimum(c.pseudo_contact_gain * foot[active],
                                          c.pseudo_contact_ceiling)
        # positional: a third of the keyword call's cost (the order is checked at import)
        state = LowState(out[_S_QUAT], out[_S_GYRO], out[_S_ACC], out[_S_Q], out[_S_DQ],
                         out[_S_TAU], foot, int(round(time_s * 1000.0)) % (2**32),
                         wireless_remote)
        if self.faults is not None:
            dt = 0.0 if self._last_time is None else max(time_s - self._last_time, 0.0)
            state = self.faults.apply(state, dt)
        self._last_time = time_s
        return state
