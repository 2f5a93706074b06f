"""The ``proprio-safe`` command line: every sub-command end to end, in-process via ``cli.main``.

Walks are short (a few simulated seconds) and use ``--state truth`` so that they grade the command
line, not the estimator.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering; must precede the first GL use

import json
import math
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import pytest

from proprio_safe import __version__, cli
from proprio_safe.sim.scene import list_scenes

WALK_KEYS = {
    "fell",
    "sim_time_s",
    "command",
    "mean_velocity",
    "base_height_mean_m",
    "final_position",
    "mpc_solve_ms",
    "qp_relaxed_count",
    "realtime_factor",
    "max_abs_torque_nm",
    "state_source",
}


def strict_json(path: Path) -> dict:
    """Reads a JSON file, failing on NaN/Infinity (not valid JSON)."""

    def reject(token: str) -> None:
        raise AssertionError(f"{path}: non-standard JSON constant {token}")

    return json.loads(path.read_text(), parse_constant=reject)


def test_version_flag_prints_the_package_version_and_the_core_build_on_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from proprio_safe._core import __build__

    assert cli.main(["--version"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1, out
    assert out.strip() == (
        f"proprio-safe {__version__} (core {__build__['version']}, {__build__['target']}, "
        f"{__build__['profile']}, features: {__build__['features'] or 'none'})"
    )
    assert __build__["version"] == __version__ and "python" in __build__["features"]


def test_module_entry_point_prints_the_version_in_a_subprocess() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "proprio_safe.cli", "--version"],
        capture_output=True, text=True, timeout=60, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"proprio-safe {__version__} (core {__version__}, "), proc.stdout


def test_no_command_prints_help_and_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main([]) == 2
    assert "COMMAND" in capsys.readouterr().out


def test_scene_list_names_every_builtin_scene(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["scene", "list"]) == 0
    listed = [line.split()[0] for line in capsys.readouterr().out.splitlines() if line.strip()]
    assert listed == list_scenes()
    assert {"flat", "paper_slopes", "cliff", "stairs"} <= set(listed)


def test_scene_render_writes_a_png_of_the_asked_size(tmp_path: Path) -> None:
    out = tmp_path / "x.png"
    assert cli.main(["scene", "render", "flat", "--out", str(out), "--width", "320",
                     "--height", "180"]) == 0
    image = iio.imread(out)
    assert image.shape[:2] == (180, 320)
    assert image[..., :3].std() > 1.0  # not a blank frame


def test_stand_on_flat_writes_json_without_a_fall(tmp_path: Path) -> None:
    out = tmp_path / "stand.json"
    assert cli.main(["stand", "--scene", "flat", "--seconds", "2", "--json", str(out)]) == 0
    result = strict_json(out)
    assert result["fell"] is False
    assert result["sim_time_s"] == pytest.approx(2.0, abs=1e-6)


def test_walk_truth_on_flat_writes_the_documented_keys_and_tracks_the_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "f.json"
    rc = cli.main(["walk", "--scene", "flat", "--command", "0.3,0,0", "--seconds", "3",
                   "--state", "truth", "--json", str(out)])
    assert rc == 0
    result = strict_json(out)
    assert WALK_KEYS <= set(result)
    assert result["fell"] is False
    assert result["state_source"] == "truth"
    assert result["config"]["state_source"] == "truth"
    assert result["sim_time_s"] == pytest.approx(3.0, abs=0.01)
    assert result["command"]["vx"] == pytest.approx(0.3)
    assert result["command"]["gait"] == "trot"
    assert {"median", "p99", "max"} <= set(result["mpc_solve_ms"])
    assert 0 < result["mpc_solve_ms"]["median"] <= result["mpc_solve_ms"]["max"]
    # physical outcome: it walked forward at about the commanded speed, at standing height
    assert result["mean_velocity"]["vx"] == pytest.approx(0.3, abs=0.06)
    assert abs(result["mean_velocity"]["vy"]) < 0.06
    assert 0.5 < result["final_position"][0] < 1.2
    assert 0.22 < result["base_height_mean_m"] < 0.34
    text = capsys.readouterr().out
    assert "did not fall" in text and f"wrote {out}" in text


def test_walk_estimator_map_method_and_cbf_switches_reach_the_config(tmp_path: Path) -> None:
    out = tmp_path / "e.json"
    rc = cli.main(["walk", "--scene", "flat", "--command", "0.2,0,0", "--seconds", "2",
                   "--estimator", "decoupled", "--map-method", "point", "--no-cbf",
                   "--json", str(out)])
    assert rc == 0
    result = strict_json(out)
    assert result["config"]["estimator"]["mode"] == "decoupled"
    assert result["config"]["estimator"]["map_method"] == "point"
    assert result["estimator"] == {"mode": "decoupled", "map_method": "point"}
    assert result["config"]["safety"]["global_cbf"] is False
    assert result["config"]["safety"]["local_cbf"] is False
    assert result["state_source"] == "estimate" and result["fell"] is False


def test_walk_route_file_sets_the_commands_and_the_duration(tmp_path: Path) -> None:
    route = tmp_path / "route.toml"
    route.write_text("[[segment]]\nduration = 1.0\n\n[[segment]]\nduration = 1.5\nvx = 0.2\n")
    out = tmp_path / "r.json"
    rc = cli.main(["walk", "--route", str(route), "--state", "truth", "--json", str(out)])
    assert rc == 0
    result = strict_json(out)
    assert result["sim_time_s"] == pytest.approx(2.5, abs=0.01)
    assert [seg["vx"] for seg in result["route"]] == [0.0, 0.2]
    assert [seg["duration"] for seg in result["route"]] == [1.0, 1.5]
    assert result["final_position"][0] > 0.05  # the second segment moved it forward


def test_demo_writes_video_plot_and_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo"
    assert cli.main(["demo", "--seconds", "3", "--state", "truth", "--out", str(out)]) == 0
    result = strict_json(out / "demo.json")
    assert result["scene"] == "paper_slopes"
    assert result["fell"] is False
    assert result["command"]["vx"] == pytest.approx(0.4)
    frames = list(iio.imiter(out / "demo.mp4", plugin="FFMPEG"))
    # one frame every 17 ticks of 2 ms over 1500 ticks
    assert len(frames) == math.ceil(1500 / 17)
    assert frames[0].shape == (360, 640, 3)
    plot = iio.imread(out / "demo.png")
    assert plot.shape[:2] == (1400, 1400)
    captured = capsys.readouterr()
    # stderr is captured, not a terminal: no progress frames at all
    assert "\r" not in captured.err and "\r" not in captured.out
    assert str(out) in captured.out


def test_demo_no_video_writes_only_plot_and_json(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    rc = cli.main(["demo", "--seconds", "1", "--state", "truth", "--no-video", "--out", str(out)])
    assert rc == 0
    assert sorted(p.name for p in out.iterdir()) == ["demo.json", "demo.png"]


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["walk", "--command", "0.3,0"], "--command"),
        (["walk", "--command", "a,b,c"], "--command"),
        (["walk", "--command", "nan,0,0"], "--command"),
        (["walk", "--command", "5,0,0", "--state", "truth"], "--command"),
        (["walk", "--gait", "gallop"], "--gait"),
        (["walk", "--scene", "no_such_scene"], "--scene"),
        (["walk", "--seconds", "0"], "--seconds"),
        (["walk", "--body-height", "0.9"], "--body-height"),
        (["walk", "--state", "magic"], "--state"),
        (["walk", "--config", "missing-config.toml"], "--config"),
        (["walk", "--route", "missing-route.toml"], "--route"),
        (["walk", "--route", "r.toml", "--gait", "walk"], "--route"),
        (["walk", "--model", "missing-go1.xml"], "--model"),
        (["walk", "--video", "walk.avi"], "--video"),
        (["walk", "--plot", "walk.jpg"], "--plot"),
        (["demo", "--seconds", "-1"], "--seconds"),
    ],
)
def test_bad_argument_exits_2_naming_the_argument(
    argv: list[str], named: str, capsys: pytest.CaptureFixture[str], tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.chdir(tmp_path)  # relative missing files stay missing; nothing is written
    assert cli.main(argv) == 2
    assert named in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv",
    [
        ["go1", "run", "--robot-ip", "127.0.0.1", "--seconds", "inf"],
        ["go1", "emulate", "--seconds", "inf"],
        ["walk", "--seconds", "inf"],
        ["stand", "--seconds", "nan"],
        ["experiment", "contact", "--seconds", "inf"],
    ],
)
def test_every_seconds_option_rejects_a_non_finite_duration_naming_it(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "argument --seconds" in err and "finite duration > 0" in err


WALK_1S = ["walk", "--scene", "flat", "--command", "0.3,0,0", "--seconds", "1", "--state", "truth"]


def test_redirected_walk_output_has_no_carriage_return_progress_frames(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "proprio_safe.cli", *WALK_1S, "--json", str(tmp_path / "w.json")],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "\r" not in proc.stdout and "\r" not in proc.stderr
    assert strict_json(tmp_path / "w.json")["fell"] is False


def _run_on_a_terminal(args: list[str], timeout_s: float = 300.0) -> tuple[int, str]:
    """Runs the CLI with stdout and stderr on a pseudo-terminal; its exit code and output."""
    import fcntl
    import os
    import pty
    import select
    import struct
    import termios
    import time

    master, slave = pty.openpty()
    # A new pseudo-terminal is 0 x 0; give it the size of an ordinary terminal window.
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen([sys.executable, "-m", "proprio_safe.cli", *args],
                            stdout=slave, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        ready, _, _ = select.select([master], [], [], 0.5)
        if ready:
            try:
                data = os.read(master, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            break
    os.close(master)
    return proc.wait(timeout=30), b"".join(chunks).decode(errors="replace")


@pytest.mark.parametrize("quiet", [False, True])
def test_walk_on_a_terminal_draws_a_progress_bar_unless_quiet(tmp_path: Path, quiet: bool) -> None:
    args = [*WALK_1S, "--json", str(tmp_path / "w.json")] + (["--quiet"] if quiet else [])
    code, out = _run_on_a_terminal(args)
    assert code == 0, out
    bar = "walk on flat" in out and "100%" in out and "1.0/1.0 s simulated" in out
    assert bar is not quiet, out
