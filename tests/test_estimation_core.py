"""Terrain, contact and state estimation of the Rust core on synthetic data.

The synthetic walk is kinematic: the trunk moves at constant velocity at a fixed height above a
known ground plane, each foot rests on the plane during its stance and follows a sine-arc swing
to the next foothold (trot, Go1-sized stance). Ground truth is used only to score.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from proprio_safe import _core
from proprio_safe.errors import ConfigError

FOOT_OFFSETS = np.array([[0.19, -0.13], [0.19, 0.13], [-0.19, -0.13], [-0.19, 0.13]])
PHASE = np.array([0.0, 0.5, 0.5, 0.0])  # trot: FR + RL, then FL + RR
IDENTITY_Q = np.array([1.0, 0.0, 0.0, 0.0])
GRAVITY = 9.81


def slope_normal(deg: float, azimuth_deg: float = 0.0) -> np.ndarray:
    """Unit normal of a plane rising at `deg` towards the azimuth `azimuth_deg`."""
    a, z = math.radians(deg), math.radians(azimuth_deg)
    return np.array([-math.sin(a) * math.cos(z), -math.sin(a) * math.sin(z), math.cos(a)])


@dataclass
class Trot:
    """Kinematic trot over the plane n . p + d = 0 (body axes = world axes)."""

    normal: np.ndarray
    d: float = 0.0
    velocity: tuple[float, float] = (0.4, 0.0)
    height: float = 0.30
    period: float = 0.5
    duty: float = 0.5
    step_height: float = 0.08
    radius: float = 0.02
    dt: float = 0.002

    def ground(self, x, y):
        n = self.normal
        return -(n[0] * x + n[1] * y + self.d) / n[2]

    def base(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        v = np.array(self.velocity)
        xy = v * t
        grad = -self.normal[:2] / self.normal[2]
        pos = np.array([xy[0], xy[1], self.ground(xy[0], xy[1]) + self.height])
        return pos, np.array([v[0], v[1], grad @ v])

    def foothold(self, leg: int, t_start: float) -> np.ndarray:
        t_mid = t_start + 0.5 * self.duty * self.period
        xy = np.array(self.velocity) * t_mid + FOOT_OFFSETS[leg]
        return np.array([xy[0], xy[1], self.ground(*xy)]) + self.radius * self.normal

    def feet(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Foot centres (4, 3), velocities (4, 3) and stance flags (4,) at time t."""
        pos, vel, stance = np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(4, dtype=bool)
        for leg in range(4):
            phase = (t / self.period + PHASE[leg]) % 1.0
            t_start = t - phase * self.period
            if phase < self.duty:
                pos[leg], stance[leg] = self.foothold(leg, t_start), True
                continue
            a, b = self.foothold(leg, t_start), self.foothold(leg, t_start + self.period)
            ts = (1.0 - self.duty) * self.period
            s = (phase - self.duty) / (1.0 - self.duty)
            pos[leg] = a + (b - a) * s + [0.0, 0.0, self.step_height * math.sin(math.pi * s)]
            vel[leg] = (b - a) / ts
            vel[leg, 2] += self.step_height * math.pi * math.cos(math.pi * s) / ts
        return pos, vel, stance

    def sensors(self, k: int, rng: np.random.Generator, noise: dict[str, float]) -> dict:
        """Sensor readings of tick k (body frame = world axes) and the truth."""
        t = k * self.dt
        base, vbase = self.base(t)
        feet, vfeet, stance = self.feet(t)

        def n(key: str, shape) -> np.ndarray:
            return noise.get(key, 0.0) * rng.standard_normal(shape)

        return {
            "quaternion": IDENTITY_Q,
            "gyro": n("gyro", 3),
            "accel": np.array([0.0, 0.0, GRAVITY]) + n("accel", 3),
            "foot_pos_body": feet - base + n("foot", (4, 3)),
            "foot_vel_body": vfeet - vbase + n("foot_vel", (4, 3)),
            "foot_force": np.where(stance, 60.0, 0.0) + n("force", 4),
            "dt": self.dt,
            "truth": (base, vbase, feet, stance),
        }


def walk_terrain(
    trot: Trot, terrain: _core.TerrainMap, ticks: int, noise: float = 0.0, seed: int = 0
) -> None:
    """Feeds the foot centres (plus white noise of std `noise`, m) with stance-like
    probabilities into `terrain`."""
    rng = np.random.default_rng(seed)
    for k in range(ticks):
        t = k * trot.dt
        base, _ = trot.base(t)
        feet, _, stance = trot.feet(t)
        terrain.recentre(base[0], base[1])
        terrain.update(feet + noise * rng.standard_normal((4, 3)), np.where(stance, 0.8, 0.02))


def started(trot: Trot, **estimator_keys: object) -> _core.Estimator:
    """An estimator with the ``estimator`` table ``estimator_keys``, reset at the walk's start."""
    est = _core.Estimator({"estimator": estimator_keys})
    base, _ = trot.base(0.0)
    feet, _, _ = trot.feet(0.0)
    est.reset(base, IDENTITY_Q, feet - base)
    return est


def run(trot: Trot, est: _core.Estimator, ticks: int, noise: dict, seed: int) -> list:
    rng = np.random.default_rng(seed)
    log = []
    for k in range(1, ticks + 1):
        s = trot.sensors(k, rng, noise)
        truth = s.pop("truth")
        log.append((est.step(**s), truth))
    return log


def known_cells(arrays: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World x, y of every cell centre and the height array."""
    h = arrays["heights"]
    r = arrays["resolution"]
    xs = arrays["x0"] + (np.arange(h.shape[1]) + 0.5) * r
    ys = arrays["y0"] + (np.arange(h.shape[0]) + 0.5) * r
    gx, gy = np.meshgrid(xs, ys)
    return gx, gy, h


def test_fused_slope_map_is_accurate_and_has_no_trench_unlike_point_updating():
    trot = Trot(slope_normal(10.0, 20.0))
    fused = _core.TerrainMap()
    point = _core.TerrainMap({"estimator": {"map_method": "point"}})
    walk_terrain(trot, fused, 2000, noise=0.003, seed=1)  # 1.6 m
    walk_terrain(trot, point, 2000, noise=0.003, seed=1)

    gx, gy, h = known_cells(fused.arrays())
    known = ~np.isnan(h)
    err = h[known] - trot.ground(gx[known], gy[known])
    rmse = float(np.sqrt(np.mean(err**2)))
    assert known.sum() > 150
    assert rmse < 0.01, f"fused map RMSE {rmse:.4f} m"

    # The strip between the left and right foot tracks (|y| < 0.08), well inside the walk.
    strip = (np.abs(gy) < 0.08) & (gx > 0.3) & (gx < 1.4)
    assert known[strip].all(), "fused map has unknown cells between the tracks"
    strip_err = h[strip] - trot.ground(gx[strip], gy[strip])
    assert np.abs(strip_err).max() < 0.01

    _, _, hp = known_cells(point.arrays())
    point_known = ~np.isnan(hp)
    assert point_known[strip].mean() < 0.5, "point updating should leave a gap between tracks"
    assert point.known_count < 0.7 * fused.known_count


def test_pca_plane_on_a_15_degree_slope_is_within_a_tenth_of_a_degree():
    trot = Trot(slope_normal(15.0, 30.0), d=-0.2)
    terrain = _core.TerrainMap()
    walk_terrain(trot, terrain, 1500, noise=0.003, seed=2)
    base, _ = trot.base(1000 * trot.dt)
    fit = terrain.fit_plane(base[:2], 0.0)
    assert fit["from_map"] and fit["cells"] >= 40
    cos = float(np.clip(np.dot(fit["normal"], trot.normal), -1.0, 1.0))
    angle = math.degrees(math.acos(cos))
    assert angle < 0.1, f"plane angle error {angle:.4f} deg"
    height = -(fit["normal"][:2] @ base[:2] + fit["d"]) / fit["normal"][2]
    assert abs(height - trot.ground(base[0], base[1])) < 0.005


NOISE = {"accel": 0.2, "gyro": 0.01, "foot": 0.002, "foot_vel": 0.05, "force": 2.0}


def test_kalman_filter_converges_on_a_noisy_constant_velocity_walk():
    trot = Trot(slope_normal(0.0), velocity=(0.5, 0.1))
    est = started(trot)
    # Reset at rest while the walk already moves at 0.51 m/s.
    np.testing.assert_array_equal(est.output().velocity, np.zeros(3))
    log = run(trot, est, 1500, NOISE, seed=3)
    vel_err = np.array([np.linalg.norm(o.velocity - t[1]) for o, t in log])
    pos_err = np.array([np.linalg.norm(o.position - t[0]) for o, t in log])
    assert vel_err[750:].mean() < 0.05, f"velocity error {vel_err[750:].mean():.3f} m/s"
    assert pos_err[-1] < 0.05, f"position error after 0.76 m: {pos_err[-1]:.3f} m"
    out = log[-1][0]
    assert out.plane_from_map
    assert np.linalg.norm(out.foot_pos_world - log[-1][1][2], axis=1).max() < 0.05


def test_coupled_base_height_error_is_smaller_than_decoupled_on_a_slope():
    errors = {}
    for mode in ("coupled", "decoupled"):
        trot = Trot(slope_normal(12.0))
        est = started(trot, mode=mode)
        log = run(trot, est, 2000, {"accel": 0.1, "foot": 0.002, "foot_vel": 0.03}, seed=5)
        errors[mode] = np.mean([abs(o.position[2] - t[0][2]) for o, t in log[1000:]])
    assert errors["coupled"] < 0.5 * errors["decoupled"], errors
    assert errors["coupled"] < 0.02, errors


def test_bad_input_is_rejected_by_name_and_leaves_the_estimate_unchanged():
    trot = Trot(slope_normal(0.0))
    est = started(trot)
    run(trot, est, 20, {}, seed=0)
    before = est.output()
    s = trot.sensors(21, np.random.default_rng(0), {})
    s.pop("truth")
    s["foot_force"] = np.array([60.0, 0.0, np.nan, 60.0])
    with pytest.raises(ValueError, match=r"estimator\.foot_force\[2\]"):
        est.step(**s)
    s["foot_force"] = np.array([60.0, 0.0, 0.0, 60.0])
    with pytest.raises(ValueError, match="foot_pos_body: shape"):
        est.step(**{**s, "foot_pos_body": np.zeros((3, 3))})
    after = est.output()
    assert after.rejected_inputs == before.rejected_inputs + 1
    np.testing.assert_array_equal(after.position, before.position)
    np.testing.assert_array_equal(after.foot_pos_world, before.foot_pos_world)
    with pytest.raises(ConfigError, match=r'estimator\.map_method: "grid" is not one of fusion'):
        _core.Estimator({"estimator": {"map_method": "grid"}})
    with pytest.raises(ConfigError, match=r"contact\.k_poss: unknown key \(expected one of k_pos,"):
        _core.Estimator({"contact": {"k_poss": 0.3}})
    with pytest.raises(ConfigError, match=r"contact\.k_pos"):
        _core.Estimator({"contact": {"k_pos": 0.3}})  # k_pos + k_force must be 1


def test_map_export_matches_point_queries_and_local_slope_exports_nothing():
    trot = Trot(slope_normal(5.0))
    est = started(trot, resolution=0.1)
    run(trot, est, 400, {}, seed=0)
    arrays = est.map_arrays()
    gx, gy, h = known_cells(arrays)
    assert h.shape == (80, 80) and arrays["known"].dtype == bool
    np.testing.assert_array_equal(arrays["known"], ~np.isnan(h))
    j, i = np.argwhere(arrays["known"])[0]
    assert est.map_height_at(gx[j, i], gy[j, i]) == pytest.approx(h[j, i])
    j, i = np.argwhere(~arrays["known"])[0]
    assert est.map_height_at(gx[j, i], gy[j, i]) is None

    slope = started(trot, map_method="local-slope")
    log = run(trot, slope, 400, {}, seed=0)
    assert np.isnan(slope.map_arrays()["heights"]).all()
    assert not log[-1][0].plane_from_map
    n = log[-1][0].plane_normal
    assert math.degrees(math.acos(n[2])) == pytest.approx(5.0, abs=0.5)


def test_hazard_search_finds_a_mapped_cliff_ahead_and_nothing_elsewhere():
    @dataclass
    class Cliff(Trot):
        def ground(self, x, y):
            return np.where(np.asarray(x) < 1.0, 0.0, -0.8)

    trot = Cliff(slope_normal(0.0))
    terrain = _core.TerrainMap()
    walk_terrain(trot, terrain, 3000)  # 2.4 m: the map covers the drop
    up = np.array([0.0, 0.0, 1.0])
    h = _core.find_hazard(terrain, [0.2, 0.0], [1.0, 0.0], up, 0.0)
    assert h is not None
    assert h["s"][2] < -0.5 and 0.5 <= h["distance"] <= 1.2
    assert 0.6 < h["s"][0] < 1.3
    setback = abs(h["s"][2]) / math.tan(math.radians(60.0))
    assert h["s"][0] - h["s_prime"][0] == pytest.approx(setback, abs=0.02)
    assert h["s_prime"][2] == pytest.approx(0.0)
    # A drop smaller than h_thr, a direction away from it, and a start beyond l_max find nothing.
    assert _core.find_hazard(terrain, [0.2, 0.0], [1.0, 0.0], up, 0.0, h_thr=0.9) is None
    assert _core.find_hazard(terrain, [0.6, 0.0], [-1.0, 0.0], up, 0.0) is None
    assert _core.find_hazard(terrain, [-1.0, 0.0], [1.0, 0.0], up, 0.0) is None
