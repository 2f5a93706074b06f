"""Scenes as data: built-in scenes, ground truth against MuJoCo's geometry, TOML format, errors."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede the first GL use

import math
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from proprio_safe.experiments.safety import CLIFF_WAYPOINTS, START_YAW
from proprio_safe.sim.scene import Scene, SceneError, list_scenes, load_scene, scene_from_dict

REQUIRED_SCENES = {
    "flat",
    "ramp10",
    "ramp15",
    "ramp20",
    "slope15",
    "paper_slopes",
    "unstructured",
    "slope_switches",
    "cliff",
    "stairs",
}
RAY_TOP = 20.0  # m; rays start here and go straight down


# ---- helpers ----------------------------------------------------------------------------------
def compiled(scene: Scene) -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = scene.world_spec().compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def ray_heights(model: mujoco.MjModel, data: mujoco.MjData, x: np.ndarray, y: np.ndarray):
    """Height of the first surface hit by a vertical ray at each point (NaN for no hit)."""
    geomid = np.zeros(1, np.int32)
    out = np.empty(len(x))
    down = np.array([0.0, 0.0, -1.0])
    for i, (xi, yi) in enumerate(zip(x, y)):
        dist = mujoco.mj_ray(model, data, np.array([xi, yi, RAY_TOP]), down, None, 1, -1, geomid)
        out[i] = RAY_TOP - dist if dist >= 0 else np.nan
    return out


def distance_to_segments(x: np.ndarray, y: np.ndarray, segments) -> np.ndarray:
    d = np.full(x.shape, np.inf)
    for (x0, y0), (x1, y1) in segments:
        ax, ay = x1 - x0, y1 - y0
        t = np.clip(((x - x0) * ax + (y - y0) * ay) / (ax * ax + ay * ay), 0.0, 1.0)
        d = np.minimum(d, np.hypot(x - x0 - t * ax, y - y0 - t * ay))
    return d


def grid_points(scene: Scene, n: int, edge_clearance: float) -> tuple[np.ndarray, np.ndarray]:
    """An n x n grid over the scene bounds, minus points near feature outlines.

    The grid is offset by an irrational fraction of its spacing: a vertical ray exactly on a
    heightfield grid line can slip between MuJoCo's triangles (a ray-casting degeneracy, not a
    geometry difference), and no point of this grid lies on one.
    """
    xmin, xmax, ymin, ymax = scene.bounds()
    fx = (np.arange(n) + math.sqrt(2.0) - 1.0) / n
    fy = (np.arange(n) + math.sqrt(3.0) - 1.0) / n
    X, Y = np.meshgrid(xmin + fx * (xmax - xmin), ymin + fy * (ymax - ymin))
    X, Y = X.ravel(), Y.ravel()
    keep = distance_to_segments(X, Y, scene.edge_segments()) > edge_clearance
    return X[keep], Y[keep]


ALL_SCENES = list_scenes()


# ---- built-in scenes --------------------------------------------------------------------------
def test_builtin_scene_list_contains_every_required_scene():
    assert REQUIRED_SCENES <= set(ALL_SCENES)


@pytest.mark.parametrize("name", ALL_SCENES)
def test_builtin_scene_builds_compiles_and_names_terrain_geoms(name):
    scene = load_scene(name)
    assert scene.name == name
    assert scene.source == f"builtin:{name}"
    model, _ = compiled(scene)
    assert model.ngeom >= 1
    for i in range(model.ngeom):
        assert model.geom(i).name.startswith("terrain_")
        assert model.geom_contype[i] == 1 and model.geom_conaffinity[i] == 1
        assert model.geom_condim[i] == 3
    assert model.nlight >= 1
    xmin, xmax, ymin, ymax = scene.bounds()
    assert xmin < scene.spawn[0] < xmax and ymin < scene.spawn[1] < ymax


@pytest.mark.parametrize("name", ALL_SCENES)
def test_height_at_matches_mujoco_ray_casts_within_1mm(name):
    scene = load_scene(name)
    model, data = compiled(scene)
    x, y = grid_points(scene, 70, edge_clearance=0.005)
    assert len(x) > 3000
    err = np.abs(ray_heights(model, data, x, y) - scene.height_at(x, y))
    assert np.all(np.isfinite(err))
    assert err.max() <= 1e-3, f"worst at ({x[err.argmax()]:.4f}, {y[err.argmax()]:.4f})"


def test_heightfield_height_matches_ray_casts_at_random_points_inside_cells():
    scene = load_scene("unstructured")
    model, data = compiled(scene)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-3.9, 3.9, 4000), rng.uniform(-3.9, 3.9, 4000)
    err = np.abs(ray_heights(model, data, x, y) - scene.height_at(x, y))
    assert err.max() <= 1e-6  # same triangulation: agreement to float32 rounding


@pytest.mark.parametrize("name", ALL_SCENES)
def test_normal_at_agrees_with_finite_differences_of_height_at(name):
    scene = load_scene(name)
    x, y = grid_points(scene, 45, edge_clearance=0.01)
    h = 1e-6
    fwd_x = (scene.height_at(x + h, y) - scene.height_at(x, y)) / h
    bwd_x = (scene.height_at(x, y) - scene.height_at(x - h, y)) / h
    fwd_y = (scene.height_at(x, y + h) - scene.height_at(x, y)) / h
    bwd_y = (scene.height_at(x, y) - scene.height_at(x, y - h)) / h
    # Points on a crease (slope change, heightfield triangle edge) have no unique gradient.
    smooth = (np.abs(fwd_x - bwd_x) < 1e-4) & (np.abs(fwd_y - bwd_y) < 1e-4)
    assert smooth.mean() > 0.97
    gx, gy = 0.5 * (fwd_x + bwd_x), 0.5 * (fwd_y + bwd_y)
    expected = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    normals = scene.normal_at(x, y)
    assert normals.shape == (len(x), 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0, atol=1e-12)
    assert np.all(normals[:, 2] > 0.0)
    np.testing.assert_allclose(normals[smooth], expected[smooth], atol=1e-5)


@pytest.mark.parametrize("name", ALL_SCENES)
def test_spawn_lies_on_the_terrain_away_from_steps(name):
    scene = load_scene(name)
    model, data = compiled(scene)
    sx, sy, sz = scene.spawn_position()
    assert sz == pytest.approx(scene.height_at(sx, sy))
    assert ray_heights(model, data, np.array([sx]), np.array([sy]))[0] == pytest.approx(
        sz, abs=1e-6
    )
    # The robot's footprint (+-0.4 m) around the spawn is free of drops and steps.
    assert distance_to_segments(np.array([sx]), np.array([sy]), scene.edge_segments())[0] > 0.4


def test_height_at_is_vectorised_and_returns_float_for_scalars():
    scene = load_scene("ramp10")
    assert isinstance(scene.height_at(3.0, 0.0), float)
    grid = scene.height_at(np.linspace(0, 10, 12)[:, None], np.linspace(-1, 1, 5)[None, :])
    assert grid.shape == (12, 5)
    assert scene.normal_at(3.0, 0.0).shape == (3,)
    assert scene.normal_at(np.zeros((2, 3)), np.zeros((2, 3))).shape == (2, 3, 3)
    assert math.isnan(scene.height_at(float("nan"), 0.0))
    assert np.all(np.isnan(scene.normal_at(0.0, float("nan"))))


@pytest.mark.parametrize("name", list_scenes())
def test_point_queries_equal_the_vectorised_ones_bit_for_bit(name):
    # height_at / normal_at of one float point take a scalar path (the simulator's per-tick
    # queries); it must give exactly the vectorised numbers, at random points, footprint corners,
    # profile knots and stair noses, and NaN for NaN input.
    scene = load_scene(name)
    rng = np.random.default_rng(0)
    xmin, xmax, ymin, ymax = scene.bounds()
    pts = list(zip(rng.uniform(xmin - 1, xmax + 1, 400), rng.uniform(ymin - 1, ymax + 1, 400)))
    for feature in scene.features:
        for x, y in feature.footprint():
            pts += [(x, y), (x + 1e-12, y), (x - 1e-12, y), (x, y + 1e-12)]
        for u in getattr(feature, "knots_u", []):
            pts.append(feature.frame.to_world(float(u), 0.0))
        if hasattr(feature, "run"):  # stairs
            pts += [feature.frame.to_world(i * feature.run, 0.1) for i in range(feature.steps + 1)]
    pts += [(math.nan, 0.0), (0.0, math.nan)]
    xs, ys = np.array(pts).T
    heights, normals = scene.height_at(xs, ys), scene.normal_at(xs, ys)
    for i, (x, y) in enumerate(pts):
        h = scene.height_at(float(x), float(y))
        assert isinstance(h, float)
        assert np.array(h).tobytes() == heights[i].tobytes(), (x, y, h, heights[i])
        assert scene.normal_at(float(x), float(y)).tobytes() == normals[i].tobytes(), (x, y)


def test_ramp_scenes_have_over_3m_of_slope_at_their_angle():
    for name, angle in (("ramp10", 10.0), ("ramp15", 15.0), ("ramp20", 20.0)):
        scene = load_scene(name)
        x = np.linspace(-2.0, 14.0, 16001)
        n = scene.normal_at(x, 0.0)
        tilt = np.degrees(np.arccos(n[:, 2]))
        up = (np.abs(tilt - angle) < 1e-6) & (n[:, 0] < 0)
        down = (np.abs(tilt - angle) < 1e-6) & (n[:, 0] > 0)
        dx = x[1] - x[0]
        for mask in (up, down):
            assert mask.sum() * dx / math.cos(math.radians(angle)) > 3.0
        assert np.argmax(up) < np.argmax(down)  # up first, then down
        assert scene.height_at(0.0, 0.0) == 0.0 and scene.height_at(13.0, 0.0) == 0.0


def test_slope15_spawns_on_a_15_degree_incline_spanning_4m():
    scene = load_scene("slope15")
    sx, sy, _ = scene.spawn
    X, Y = np.meshgrid(np.linspace(sx - 2, sx + 2, 41), np.linspace(sy - 2, sy + 2, 41))
    tilt = np.degrees(np.arccos(scene.normal_at(X, Y)[..., 2]))
    np.testing.assert_allclose(tilt, 15.0, atol=1e-9)
    assert scene.height_at(sx, sy) > 0.5


def test_paper_slopes_has_two_slopes_of_different_angles_around_a_platform():
    scene = load_scene("paper_slopes")
    x = np.linspace(-1.0, 10.0, 11001)
    tilt = np.round(np.degrees(np.arccos(scene.normal_at(x, 0.0)[:, 2])), 6)
    assert set(np.unique(tilt)) == {0.0, 10.0, 15.0}
    h = scene.height_at(x, 0.0)
    platform = h[(tilt == 0.0) & (h > 0.1)]
    assert platform.max() - platform.min() < 1e-12
    assert 0.2 < platform.min() < 0.6
    course_end = x[np.nonzero(h > 0.0)[0][-1]]
    assert 8.0 <= course_end - scene.spawn[0] <= 10.0


def test_slope_switches_has_many_plane_slope_transitions():
    scene = load_scene("slope_switches")
    x = np.linspace(-0.5, 12.0, 12501)
    tilt = np.round(np.degrees(np.arccos(scene.normal_at(x, 0.0)[:, 2])), 6)
    transitions = np.count_nonzero(np.diff(tilt) != 0.0)
    assert transitions >= 8
    assert {10.0, 15.0} <= set(np.unique(tilt))


def test_stairs_has_at_least_six_steps_of_10cm_rise_and_30cm_run():
    scene = load_scene("stairs")
    x = np.linspace(0.0, 5.3, 53001)  # spawn to just before the landing ends at 5.4 m
    h = scene.height_at(x, 0.0)
    up = np.diff(h) > 1e-9
    assert np.count_nonzero(up) >= 6
    np.testing.assert_allclose(np.diff(h)[up], 0.10, atol=1e-12)
    assert np.all(np.diff(h) > -1e-9)  # no step down before the landing ends
    nose = x[1:][up]
    np.testing.assert_allclose(np.diff(nose), 0.30, atol=2e-4)


def test_unstructured_relief_is_a_few_cm_smooth_and_walkable():
    scene = load_scene("unstructured")
    sx, sy, _ = scene.spawn
    X, Y = np.meshgrid(np.linspace(sx - 3, sx + 3, 601), np.linspace(sy - 3, sy + 3, 601))
    h = scene.height_at(X, Y)
    assert 0.03 < h.max() - h.min() < 0.15
    tilt = np.degrees(np.arccos(scene.normal_at(X, Y)[..., 2]))
    assert tilt.max() < 20.0
    assert (tilt > 3.0).mean() > 0.1  # genuinely uneven, not flat
    # Neighbouring triangles meet at small crease angles: smooth under a 0.02 m foot.
    n = scene.normal_at(X, Y)
    crease = np.degrees(np.arccos(np.clip((n[:, 1:] * n[:, :-1]).sum(axis=-1), -1.0, 1.0)))
    assert crease.max() < 8.0


def test_unstructured_terrain_is_reproducible_from_its_seed():
    a, b = load_scene("unstructured"), load_scene("unstructured")
    x = np.linspace(-3, 3, 1000)
    np.testing.assert_array_equal(a.height_at(x, 0.3 * x), b.height_at(x, 0.3 * x))
    d = a.to_dict()
    d["feature"][0]["seed"] = 8
    other = scene_from_dict(d)
    assert np.abs(other.height_at(x, 0.3 * x) - a.height_at(x, 0.3 * x)).max() > 0.005


def test_cliff_declares_front_and_left_edges_with_drops_over_half_a_metre():
    # The safety experiment approaches the front edge from the start point on the plateau and
    # then turns left towards the left edge.
    scene = load_scene("cliff")
    sx, sy = CLIFF_WAYPOINTS[-1].x, CLIFF_WAYPOINTS[-1].y
    top = scene.height_at(sx, sy)
    assert 0.6 <= top <= 0.9
    assert len(scene.cliff_edges) >= 2
    heading = np.array([math.cos(START_YAW), math.sin(START_YAW)])
    left = np.array([-heading[1], heading[0]])
    for k, direction in enumerate((heading, left)):
        (x0, y0), (x1, y1) = scene.cliff_edges[k]
        mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2]) - [sx, sy]
        assert mid @ direction > 1.0  # edge 0 ahead of the start point, edge 1 to its left
        along = np.array([x1 - x0, y1 - y0])
        assert abs(along @ direction) < 1e-9  # the edge runs across that direction
    for (x0, y0), (x1, y1) in scene.cliff_edges:
        t = np.linspace(0.02, 0.98, 50)
        px, py = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        nx, ny = -(y1 - y0), x1 - x0
        nx, ny = nx / math.hypot(nx, ny), ny / math.hypot(nx, ny)
        a = scene.height_at(px + 0.02 * nx, py + 0.02 * ny)
        b = scene.height_at(px - 0.02 * nx, py - 0.02 * ny)
        assert np.all(np.abs(a - b) > 0.5)


def test_cliff_lower_ground_beyond_both_edges_is_flat_and_the_route_climbs_a_walkable_ramp():
    scene = load_scene("cliff")
    sx, sy, _ = scene.spawn
    assert scene.height_at(sx, sy) == 0.0  # the robot starts on the lower ground
    # 1 m of flat lower ground beyond each declared edge, along its whole length.
    sx0, sy0 = CLIFF_WAYPOINTS[-1].x, CLIFF_WAYPOINTS[-1].y
    for (x0, y0), (x1, y1) in scene.cliff_edges[:2]:
        t = np.linspace(0.0, 1.0, 60)
        px, py = x0 + t * (x1 - x0), y0 + t * (y1 - y0)
        nx, ny = -(y1 - y0), x1 - x0
        norm = math.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        if nx * (sx0 - x0) + ny * (sy0 - y0) > 0:  # point the normal away from the plateau
            nx, ny = -nx, -ny
        for d in np.linspace(0.02, 1.0, 20):
            np.testing.assert_array_equal(scene.height_at(px + d * nx, py + d * ny), 0.0)
    # The collection route's legs: no step higher than 1 cm between points 1 cm apart, no slope
    # steeper than 15 deg, and the last legs on the plateau top.
    x, y = sx, sy
    for wp in CLIFF_WAYPOINTS:
        n = max(2, int(math.hypot(wp.x - x, wp.y - y) / 0.01))
        px, py = np.linspace(x, wp.x, n), np.linspace(y, wp.y, n)
        z = scene.height_at(px, py)
        assert np.all(np.isfinite(z))
        assert np.max(np.abs(np.diff(z))) < 0.01, (wp, np.max(np.abs(np.diff(z))))
        assert np.min(scene.normal_at(px, py)[..., 2]) >= math.cos(math.radians(15.0)) - 1e-9
        x, y = wp.x, wp.y
    assert scene.height_at(x, y) == scene.height_at(CLIFF_WAYPOINTS[-2].x, CLIFF_WAYPOINTS[-2].y)
    # 1.2 m x 2 m of flat plateau around the start point for approaches within +-30 deg.
    X, Y = np.meshgrid(np.linspace(sx0 - 0.4, sx0 + 0.8, 25), np.linspace(sy0 - 1.0, sy0 + 1.0, 41))
    np.testing.assert_array_equal(scene.height_at(X, Y), scene.height_at(sx0, sy0))


# ---- custom scenes and the TOML format --------------------------------------------------------
CUSTOM_TOML = """
name = "custom"
description = "every kind, rotated, with per-feature friction"
friction = 0.9
floor = { friction = 0.7 }
spawn = { x = -3.0, y = 0.0, yaw_deg = 30.0 }

[[feature]]
kind = "box"
center = [0.5, 3.0]
size = [1.2, 0.8]
height = 0.25
heading_deg = 20.0
friction = 0.4
rgba = [0.9, 0.1, 0.1, 1.0]

[[feature]]
kind = "ramp"
name = "ice_ramp"
start = [0.0, -3.0]
heading_deg = 135.0
width = 1.5
angle_deg = 12.5
rise = 0.3
plateau = 0.8
friction = [0.2, 0.01, 0.001]

[[feature]]
kind = "stairs"
start = [3.0, 0.0]
heading_deg = -70.0
steps = 4
rise = 0.12
run = 0.28
width = 1.0
landing = 0.5

[[feature]]
kind = "cliff"
center = [6.0, 4.0]
size = [2.0, 3.0]
height = 0.65
heading_deg = 10.0
drop_edges = ["front", "left"]

[[feature]]
kind = "rough"
center = [-1.0, 6.0]
size = [3.0, 2.0]
heading_deg = 33.0
seed = 11
level = 0.05
border = 0.4
depressions = 4
slopes = 3

[[feature]]
kind = "profile"
start = [-6.0, -4.0]
heading_deg = 90.0
width = 2.0
start_height = 0.1
segments = [[1.0, 5.0], [0.5, 0.0], [1.0, -20.0]]
"""


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_custom_scene_with_every_kind_matches_ray_casts_and_sets_friction(tmp_path):
    scene = load_scene(write(tmp_path, CUSTOM_TOML))
    assert scene.source == str(tmp_path / "scene.toml")
    assert {f.kind for f in scene.features} == {
        "box",
        "ramp",
        "stairs",
        "cliff",
        "rough",
        "profile",
    }
    model, data = compiled(scene)
    x, y = grid_points(scene, 90, edge_clearance=0.005)
    err = np.abs(ray_heights(model, data, x, y) - scene.height_at(x, y))
    assert err.max() <= 1e-3
    friction = {model.geom(i).name: model.geom_friction[i].copy() for i in range(model.ngeom)}
    np.testing.assert_allclose(friction["terrain_floor"], [0.7, 0.005, 0.0001])
    np.testing.assert_allclose(friction["terrain_0_box"], [0.4, 0.005, 0.0001])
    np.testing.assert_allclose(friction["terrain_ice_ramp_seg0"], [0.2, 0.01, 0.001])
    np.testing.assert_allclose(friction["terrain_2_stairs_step0"], [0.9, 0.005, 0.0001])
    assert len(scene.cliff_edges) == 2
    assert scene.spawn[2] == pytest.approx(math.radians(30.0))
    box = model.geom("terrain_0_box").id
    np.testing.assert_allclose(model.geom_rgba[box], [0.9, 0.1, 0.1, 1.0], atol=1e-6)
    assert model.geom_matid[box] == -1


def test_toml_round_trip_reproduces_config_and_heights(tmp_path):
    scene = load_scene(write(tmp_path, CUSTOM_TOML))
    again = load_scene(write(tmp_path, scene.to_toml(), "again.toml"))
    assert again.to_dict() == scene.to_dict()
    x, y = grid_points(scene, 120, edge_clearance=0.0)
    np.testing.assert_array_equal(again.height_at(x, y), scene.height_at(x, y))
    assert again.cliff_edges == scene.cliff_edges
    from_dict = scene_from_dict(scene.to_dict())
    np.testing.assert_array_equal(from_dict.height_at(x, y), scene.height_at(x, y))


def test_to_mjcf_reloads_to_the_same_terrain():
    scene = load_scene("paper_slopes")
    model = mujoco.MjModel.from_xml_string(scene.to_mjcf())
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    x, y = grid_points(scene, 30, edge_clearance=0.005)
    np.testing.assert_allclose(ray_heights(model, data, x, y), scene.height_at(x, y), atol=1e-6)


def test_add_to_spec_places_terrain_beside_other_bodies():
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="probe", pos=[0, 0, 1])
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05], name="probe_ball")
    load_scene("stairs").add_to_spec(spec)
    model = spec.compile()
    names = [model.geom(i).name for i in range(model.ngeom)]
    assert "probe_ball" in names
    assert all(n.startswith("terrain_") for n in names if n != "probe_ball")


def test_floor_can_be_removed_leaving_nan_height_off_the_features():
    scene = scene_from_dict(
        {
            "name": "island",
            "floor": False,
            "feature": [{"kind": "box", "center": [0, 0], "size": [2, 2], "height": 0.3}],
        }
    )
    assert scene.height_at(0.0, 0.0) == pytest.approx(0.3)
    assert math.isnan(scene.height_at(5.0, 0.0))
    assert np.all(np.isnan(scene.normal_at(5.0, 0.0)))
    model, _ = compiled(scene)
    assert "terrain_floor" not in [model.geom(i).name for i in range(model.ngeom)]


# ---- bad input --------------------------------------------------------------------------------
BASE = 'name = "bad"\n'
RAMP = (
    BASE + '[[feature]]\nkind = "box"\ncenter = [0, 0]\nsize = [1, 1]\nheight = 0.2\n'
    '[[feature]]\nkind = "ramp"\nstart = [0, 0]\nwidth = 1\nlength = 2\n'
)

BAD_CASES = {
    "malformed_toml": (BASE + "spawn = {x = 1,, y = 2}\n", ["malformed TOML"]),
    "unknown_top_key": (BASE + "gravity = 9.81\n", ["gravity", "unknown key", "expected one of"]),
    "unknown_feature_key": (
        RAMP + "angle_deg = 10\ncolour = 'red'\n",
        ["feature[1].colour", "unknown key", "'rgba'", "'plateau'", "'friction'"],
    ),
    "wrong_type": (RAMP + 'angle_deg = "steep"\n', ["feature[1].angle_deg", "expected a finite"]),
    "angle_at_90": (RAMP + "angle_deg = 90\n", ["feature[1].angle_deg", "< 90", "90.0"]),
    "angle_beyond_90": (RAMP + "angle_deg = 120.0\n", ["feature[1].angle_deg", "< 90"]),
    "negative_size": (
        BASE + '[[feature]]\nkind = "box"\ncenter = [0, 0]\nsize = [1, -2]\nheight = 0.2\n',
        ["feature[0].size", "> 0"],
    ),
    "negative_stair_rise": (
        BASE + '[[feature]]\nkind = "stairs"\nstart = [0, 0]\nsteps = 3\nrise = -0.1\n'
        "run = 0.3\nwidth = 1\n",
        ["feature[0].rise", "> 0"],
    ),
    "unknown_kind": (
        BASE + '[[feature]]\nkind = "volcano"\n',
        ["feature[0].kind", "one of", "ramp", "volcano"],
    ),
    "missing_required_key": (
        BASE + '[[feature]]\nkind = "cliff"\ncenter = [0, 0]\nsize = [1, 1]\nheight = 0.7\n',
        ["feature[0].drop_edges", "required"],
    ),
    "bad_drop_edge": (
        BASE + '[[feature]]\nkind = "cliff"\ncenter = [0, 0]\nsize = [1, 1]\nheight = 0.7\n'
        'drop_edges = ["front", "up"]\n',
        ["feature[0].drop_edges", "front"],
    ),
    "length_and_rise": (
        RAMP + "angle_deg = 10\nrise = 0.3\n",
        ["feature[1].length", "exactly one"],
    ),
    "bool_is_not_a_number": (BASE + "friction = true\n", ["friction", "expected a finite"]),
    "non_positive_friction": (BASE + "friction = 0.0\n", ["friction", "> 0"]),
    "spawn_off_the_ground": (BASE + "floor = false\n", ["spawn", "on the terrain"]),
    "spawn_missing_y": (BASE + "spawn = {x = 1.0}\n", ["spawn.y", "required"]),
    "bad_profile_segment": (
        BASE + '[[feature]]\nkind = "profile"\nstart = [0, 0]\nwidth = 1\n'
        "segments = [[1.0, 5.0], [0.0, 5.0]]\n",
        ["feature[0].segments[1]", "length > 0"],
    ),
    "too_steep_rough_ground": (
        BASE + '[[feature]]\nkind = "rough"\ncenter = [0, 0]\nsize = [4, 4]\nseed = 1\n'
        "depressions = 20\ndepression_depth = [0.3, 0.4]\ndepression_radius = [0.2, 0.3]\n",
        ["feature[0].max_slope_deg", "steepest triangle"],
    ),
    "duplicate_names": (
        BASE + '[[feature]]\nkind = "box"\nname = "a"\ncenter = [0, 0]\nsize = [1, 1]\n'
        'height = 0.2\n[[feature]]\nkind = "box"\nname = "a"\ncenter = [3, 0]\n'
        "size = [1, 1]\nheight = 0.2\n",
        ["feature[1].name", "unique"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_scene_file_raises_scene_error_naming_file_key_and_expectation(tmp_path, case):
    text, fragments = BAD_CASES[case]
    path = write(tmp_path, text, f"{case}.toml")
    with pytest.raises(SceneError) as info:
        load_scene(path)
    message = str(info.value)
    assert message.startswith(str(path))
    for fragment in fragments:
        assert fragment in message, message
    assert isinstance(info.value, ValueError)


def test_unknown_builtin_name_lists_the_available_scenes():
    with pytest.raises(SceneError) as info:
        load_scene("moon_base")
    message = str(info.value)
    assert "builtin:moon_base" in message
    for name in REQUIRED_SCENES:
        assert repr(name) in message


def test_missing_scene_file_raises_scene_error_naming_it(tmp_path):
    path = tmp_path / "absent.toml"
    with pytest.raises(SceneError, match="absent.toml"):
        load_scene(path)


def test_scene_from_dict_rejects_non_table_features():
    with pytest.raises(SceneError, match=r"<dict>: feature: expected an array of tables"):
        scene_from_dict({"name": "x", "feature": {"kind": "box"}})
    with pytest.raises(SceneError, match=r"feature\[0\]: expected a table"):
        scene_from_dict({"name": "x", "feature": [3]})


# ---- rendering --------------------------------------------------------------------------------
def test_render_scene_writes_a_non_uniform_png_of_the_requested_size(tmp_path):
    from proprio_safe.viz.scene_render import render_scene

    out = render_scene(load_scene("cliff"), tmp_path / "renders" / "cliff.png", 320, 200)
    assert out.is_file()
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = iio.imread(out)
    assert image.shape[:2] == (200, 320)
    assert image.reshape(-1, image.shape[-1]).std(axis=0).min() > 10.0
