"""Faults of a real Go1's proprioception, injected after the sensor model's noise.

Every fault is off in :class:`SensorFaults` () (the paper's experiments) and on in
:meth:`SensorFaults.realistic`. All draws come from the sensor model's seeded generator, so a run
is a function of its seed. Default magnitudes of the ``realistic`` preset and their sources are in
docs/sensors.md.

- foot force: per leg, reading = scale_i * reading + offset_i + drift_i(t), with offset_i and
  scale_i drawn once per episode and drift_i a random walk (slow temperature drift);
- IMU stale runs: with a probability per tick the IMU (quaternion, gyro, accelerometer) repeats
  its previous sample, bit for bit, for a run of 1..``imu_stale_max_run`` ticks;
- IMU bias drift: the gyro and accelerometer biases (constant per episode in
  :class:`~proprio_safe.sim.sensors.SensorConfig`) also wander as random walks;
- encoder quantisation: joint angles rounded to ``encoder_resolution_rad``;
- lost LowState: with a probability per tick the whole previous LowState is delivered again
  (the UDP packet of this tick never arrived, the driver hands on the last one).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields
from typing import Any, Optional, Union

import numpy as np

from ..config import read_toml_file
from ..errors import ConfigError
from ..lowlevel import NUM_LEGS, LowState


def _check(name: str, value: Any, lo: float, hi: float) -> None:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(f"SensorFaults.{name}: {value!r} (expected a number in [{lo}, {hi}])")


@dataclass(frozen=True)
class SensorFaults:
    """Fault magnitudes; zero means off.

    Attributes:
        foot_force_offset_std: std of each leg's constant reading offset, sensor units.
        foot_force_scale_std: std of each leg's relative scale error (reading x (1 + e)).
        foot_force_drift_std: random-walk intensity of each leg's offset, units / sqrt(s).
        imu_stale_prob: probability per tick that a stale run starts.
        imu_stale_max_run: longest stale run, ticks (run length uniform in 1..max).
        gyro_bias_walk_std: random-walk intensity of each gyro axis's bias, rad/s / sqrt(s).
        accel_bias_walk_std: random-walk intensity of each accelerometer axis's bias,
            m/s^2 / sqrt(s).
        encoder_resolution_rad: joint-angle quantisation step, rad (0: exact).
        lost_state_prob: probability per tick that the previous LowState is delivered again.
    """

    foot_force_offset_std: float = 0.0
    foot_force_scale_std: float = 0.0
    foot_force_drift_std: float = 0.0
    imu_stale_prob: float = 0.0
    imu_stale_max_run: int = 10
    gyro_bias_walk_std: float = 0.0
    accel_bias_walk_std: float = 0.0
    encoder_resolution_rad: float = 0.0
    lost_state_prob: float = 0.0

    def __post_init__(self) -> None:
        _check("foot_force_offset_std", self.foot_force_offset_std, 0.0, 1e3)
        _check("foot_force_scale_std", self.foot_force_scale_std, 0.0, 0.5)
        _check("foot_force_drift_std", self.foot_force_drift_std, 0.0, 1e2)
        _check("imu_stale_prob", self.imu_stale_prob, 0.0, 1.0)
        if not (isinstance(self.imu_stale_max_run, int) and not isinstance(
                self.imu_stale_max_run, bool) and self.imu_stale_max_run >= 1):
            raise ConfigError(f"SensorFaults.imu_stale_max_run: {self.imu_stale_max_run!r} "
                             "(expected an integer >= 1)")
        _check("gyro_bias_walk_std", self.gyro_bias_walk_std, 0.0, 1.0)
        _check("accel_bias_walk_std", self.accel_bias_walk_std, 0.0, 10.0)
        _check("encoder_resolution_rad", self.encoder_resolution_rad, 0.0, 0.1)
        _check("lost_state_prob", self.lost_state_prob, 0.0, 0.5)

    @property
    def active(self) -> bool:
        """Whether any fault is on."""
        return any(getattr(self, f.name) for f in fields(self) if f.name != "imu_stale_max_run")

    @classmethod
    def realistic(cls) -> SensorFaults:
        """The magnitudes of a real Go1 (docs/sensors.md gives each one's source)."""
        return cls(foot_force_offset_std=20.0, foot_force_scale_std=0.1,
                   foot_force_drift_std=0.5, imu_stale_prob=0.005, imu_stale_max_run=10,
                   gyro_bias_walk_std=1e-4, accel_bias_walk_std=2e-3,
                   encoder_resolution_rad=2.0 * math.pi / (2**15 * 9.1),
                   lost_state_prob=0.002)

    @classmethod
    def from_dict(cls, table: dict[str, Any],
                  base: Optional[SensorFaults] = None) -> SensorFaults:
        """From a TOML table: other keys override ``base`` (default: all off), or the preset
        named by ``preset = "realistic"`` (``"none"``/``"ideal"``: all off). Unknown keys are an
        error naming them.

        Raises:
            ConfigError: naming the bad key or value.
        """
        if not isinstance(table, dict):
            raise ConfigError(f"SensorFaults: {table!r} (expected a table of fault magnitudes)")
        table = dict(table)
        preset = table.pop("preset", None)
        if preset not in (None, "none", "ideal", "realistic"):
            raise ConfigError(
                f"SensorFaults.preset: {preset!r} (expected 'none', 'ideal' or 'realistic')"
            )
        if preset is not None or base is None:
            base = cls.realistic() if preset == "realistic" else cls()
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(table) - known)
        if unknown:
            raise ConfigError(f"SensorFaults: unknown keys {unknown} (expected some of "
                             f"{sorted(known)} or 'preset')")
        values = {f.name: getattr(base, f.name) for f in fields(cls)}
        values.update(table)
        return cls(**values)

    @classmethod
    def from_toml(cls, path: Union[str, os.PathLike]) -> SensorFaults:
        """From the ``[faults]`` table of a TOML file (the whole file if it has none).

        Raises:
            ConfigError: a malformed file or a bad key, naming the file and the key.
        """
        data = read_toml_file(path, "sensor faults")
        try:
            return cls.from_dict(data.get("faults", data))
        except ConfigError as e:
            raise ConfigError(f"{os.fspath(path)}: {e}") from None


class FaultInjector:
    """Applies :class:`SensorFaults` to LowStates tick by tick, and counts what it injected."""

    def __init__(self, faults: SensorFaults) -> None:
        self.faults = faults
        self.counts: dict[str, int] = {}
        self.reset(np.random.default_rng(0))

    def reset(self, rng: np.random.Generator) -> None:
        """New per-episode offsets and scales from ``rng``; counters back to zero."""
        f = self.faults
        self._rng = rng
        self.force_offset = rng.normal(0.0, 1.0, NUM_LEGS) * f.foot_force_offset_std
        self.force_scale = 1.0 + rng.normal(0.0, 1.0, NUM_LEGS) * f.foot_force_scale_std
        self.force_drift = np.zeros(NUM_LEGS)
        self.gyro_bias_walk = np.zeros(3)
        self.accel_bias_walk = np.zeros(3)
        self._stale_left = 0
        self._last_imu: Optional[tuple[np.ndarray, np.ndarray, np.ndarray]] = None
        self._last_state: Optional[LowState] = None
        self.counts = {"imu_stale_ticks": 0, "lost_states": 0}

    def apply(self, state: LowState, dt: float) -> LowState:
        """The faulty version of ``state`` (modified in place where it is new), ``dt`` s after
        the previous one."""
        f = self.faults
        rng = self._rng
        if self._last_state is not None and f.lost_state_prob and rng.random() < f.lost_state_prob:
            self.counts["lost_states"] += 1
            return self._last_state
        if f.foot_force_drift_std:
            self.force_drift += rng.normal(0.0, 1.0, NUM_LEGS) * (f.foot_force_drift_std
                                                                   * math.sqrt(dt))
        if f.foot_force_offset_std or f.foot_force_scale_std or f.foot_force_drift_std:
            ff = state.foot_force
            ff *= self.force_scale
            ff += self.force_offset + self.force_drift
        if f.gyro_bias_walk_std or f.accel_bias_walk_std:
            root_dt = math.sqrt(dt)
            self.gyro_bias_walk += rng.normal(0.0, 1.0, 3) * (f.gyro_bias_walk_std * root_dt)
            self.accel_bias_walk += rng.normal(0.0, 1.0, 3) * (f.accel_bias_walk_std * root_dt)
            state.gyroscope += self.gyro_bias_walk
            state.accelerometer += self.accel_bias_walk
        if f.encoder_resolution_rad:
            q = state.q
            np.round(q / f.encoder_resolution_rad, out=q)
            q *= f.encoder_resolution_rad
        if f.imu_stale_prob:
            if self._stale_left == 0 and self._last_imu is not None \
                    and rng.random() < f.imu_stale_prob:
                self._stale_left = int(rng.integers(1, f.imu_stale_max_run + 1))
            if self._stale_left > 0 and self._last_imu is not None:
                self._stale_left -= 1
                self.counts["imu_stale_ticks"] += 1
                quat, gyro, acc = self._last_imu
                state.quaternion[:] = quat
                state.gyroscope[:] = gyro
                state.accelerometer[:] = acc
            self._last_imu = (state.quaternion.copy(), state.gyroscope.copy(),
                              state.accelerometer.copy())
        self._last_state = state
        return state
