"""Video recording and walk plots: files that read back with the right size and content."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede the first GL use

import math
from pathlib import Path

import imageio.v2 as iio2
import imageio.v3 as iio
import numpy as np
import pytest

from proprio_safe.lowlevel import MotorCommand
from proprio_safe.sim import Go1Sim
from proprio_safe.sim.scene import load_scene
from proprio_safe.viz.plots import RECORD_KEYS, plot_walk, terrain_attitude
from proprio_safe.viz.video import VideoRecorder, frames_every


def test_frame_spacing_plays_in_real_time_at_500_hz() -> None:
    assert frames_every(30.0, 0.002) == 17
    with pytest.raises(ValueError, match="fps"):
        frames_every(0.0, 0.002)


def test_one_second_of_damped_sim_gives_a_readable_mp4_with_every_frame(tmp_path: Path) -> None:
    sim = Go1Sim("flat")
    cmd = MotorCommand.zeros()
    cmd.kd[:] = 2.0  # joint damping only: the robot sinks slowly, which the frames must show
    path = tmp_path / "sub" / "damped.mp4"
    ticks = 500  # 1 s at 2 ms
    with VideoRecorder(sim, path, width=320, height=180) as rec:
        assert rec.frame_every == 17
        assert rec.fps == pytest.approx(1.0 / (17 * 0.002))
        for tick in range(ticks):
            if tick % rec.frame_every == 0:
                rec.capture()
            sim.step(cmd)
    frames = list(iio.imiter(path, plugin="FFMPEG"))
    assert len(frames) == math.ceil(ticks / 17) == rec.frames
    assert frames[0].shape == (180, 320, 3)
    assert frames[0].std() > 5.0  # an image, not a blank frame
    # the robot sagged under damping alone: first and last frames differ
    assert np.abs(frames[0].astype(float) - frames[-1].astype(float)).mean() > 0.5
    meta = iio2.get_reader(path).get_meta_data()
    assert meta["fps"] == pytest.approx(rec.fps, abs=0.01)


def test_video_recorder_binds_to_the_first_sim_it_is_called_with(tmp_path: Path) -> None:
    sim = Go1Sim("flat")
    rec = VideoRecorder(None, tmp_path / "late.mp4", width=160, height=90)
    rec(sim, None)  # the run_walk frame_callback signature
    with pytest.raises(ValueError, match="sim"):
        rec.capture(Go1Sim("flat"))
    rec.close()
    rec.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        rec.capture()
    assert len(list(iio.imiter(tmp_path / "late.mp4", plugin="FFMPEG"))) == 1


def test_video_recorder_rejects_odd_sizes_and_unknown_cameras(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="width"):
        VideoRecorder(None, tmp_path / "a.mp4", width=641)
    with pytest.raises(ValueError, match="camera"):
        VideoRecorder(Go1Sim("flat"), tmp_path / "b.mp4", camera="no_such_camera")


def synthetic_records(n: int = 200) -> dict[str, np.ndarray]:
    """A straight 0.3 m/s walk along +x up ramp10's start, 50 Hz, with a small estimate drift."""
    scene = load_scene("ramp10")
    t = np.arange(n) * 0.02
    x = 0.3 * t
    ground = np.asarray(scene.height_at(x, np.zeros(n)))
    pos = np.stack([x, 0.01 * np.sin(t), ground + 0.28], axis=1)
    return {
        "t": t,
        "base_pos": pos,
        "base_rpy": np.stack([0.01 * np.sin(5 * t), -0.05 * np.ones(n), np.zeros(n)], axis=1),
        "base_vel_body": np.stack([0.3 + 0.02 * np.sin(20 * t), np.zeros(n), np.zeros(n)], axis=1),
        "est_pos": pos + np.array([0.01, 0.0, 0.0]) * t[:, None],
        "command": np.tile([0.3, 0.0, 0.0], (n, 1)),
        "terrain_z": ground,
    }


RESULT = {
    "scene": "ramp10",
    "fell": False,
    "fell_at_s": None,
    "sim_time_s": 4.0,
    "command": {"vx": 0.3, "vy": 0.0, "yaw_rate": 0.0, "gait": "trot", "body_height": 0.28},
    "mean_velocity": {"vx": 0.3, "vy": 0.0, "wz": 0.0},
    "state_source": "truth",
}


def test_plot_walk_writes_a_png_of_the_asked_size_with_content(tmp_path: Path) -> None:
    out = plot_walk(synthetic_records(), RESULT, tmp_path / "p" / "walk.png",
                    scene=load_scene("ramp10"), size_px=(1000, 900))
    image = iio.imread(out)
    assert image.shape[:2] == (900, 1000)
    rgb = image[..., :3].astype(float)
    assert rgb.std() > 10.0
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 200  # lines, colour map, text


def test_plot_walk_marks_a_fall_and_works_without_scene_or_estimate(tmp_path: Path) -> None:
    rec = synthetic_records()
    rec["est_pos"] = np.zeros((0, 3))
    result = dict(RESULT, fell=True, fell_at_s=3.0)
    out = plot_walk(rec, result, tmp_path / "fell.png")
    assert iio.imread(out).shape[:2] == (1400, 1400)


@pytest.mark.parametrize("key", sorted(RECORD_KEYS))
def test_plot_walk_names_a_missing_record(key: str, tmp_path: Path) -> None:
    rec = synthetic_records()
    del rec[key]
    with pytest.raises(ValueError, match=f"records.{key}"):
        plot_walk(rec, RESULT, tmp_path / "x.png")


def test_terrain_attitude_is_nose_up_walking_up_a_slope_and_rolled_across_it() -> None:
    scene = load_scene("ramp10")
    # the steepest point along y = 0: on the ramp, whose rise is along x
    xs = np.linspace(*scene.bounds()[:2], 400)
    normals = np.asarray(scene.normal_at(xs, np.zeros_like(xs)))
    i = int(np.argmax(np.abs(normals[:, 0])))
    xy = np.array([[xs[i], 0.0]])
    slope = math.atan(abs(normals[i, 0]) / normals[i, 2])
    assert slope == pytest.approx(math.radians(10.0), abs=1e-6)
    sign = -np.sign(normals[i, 0])  # +1 if the ground rises along +x
    roll, pitch = terrain_attitude(scene, xy, np.array([0.0]))
    assert pitch[0] == pytest.approx(-sign * slope, abs=1e-9)  # nose up going uphill
    assert roll[0] == pytest.approx(0.0, abs=1e-9)
    # facing +y (yaw 90 deg) the rise along +x is to the right: left side down, roll < 0
    roll, pitch = terrain_attitude(scene, xy, np.array([math.pi / 2]))
    assert roll[0] == pytest.approx(-sign * slope, abs=1e-9)
    assert pitch[0] == pytest.approx(0.0, abs=1e-9)
