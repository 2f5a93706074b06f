"""`proprio-safe view` in a real window: under Xvfb with a script of timed keys, then a
screenshot of the display (Xvfb is installed by .ci/run)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest


def _start_xvfb() -> tuple[subprocess.Popen, str]:
    if shutil.which("Xvfb") is None:
        pytest.fail("Xvfb is not installed (apt-get install xvfb; .ci/run installs it)")
    read, write = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "1280x720x24",
                             "-nolisten", "tcp"], pass_fds=(write,), stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as f:
        number = f.readline().strip()  # Xvfb writes its display number once it accepts clients
    assert number.isdigit(), f"Xvfb did not report a display: {number!r}"
    return proc, f":{number}"


def _teal_pixels(png: Path) -> int:
    """Pixels of the map's colour for a flat map (the middle of the height ramp: teal, hue
    150-200 deg), saturated; the grey floor, dark robot and pale sky have none."""
    from PIL import Image

    hsv = np.asarray(Image.open(png).convert("HSV"), dtype=float)
    hue, sat, val = hsv[..., 0] * 360 / 255, hsv[..., 1] / 255, hsv[..., 2] / 255
    return int(np.sum((sat > 0.35) & (hue >= 150) & (hue < 200) & (val > 0.15)))


def test_view_under_xvfb_walks_with_scripted_keys_and_draws_map_overlay(tmp_path):
    from PIL import ImageGrab

    script = tmp_path / "keys.txt"
    script.write_text("0.3 2   # trot\n0.6 up\n0.8 up\n1.0 up   # vx 0.3 m/s\n")
    summary = tmp_path / "view.json"
    xvfb, display = _start_xvfb()
    env = dict(os.environ, DISPLAY=display)  # the proprio_safe this test process imports
    view = subprocess.Popen(
        [sys.executable, "-m", "proprio_safe.cli", "view", "--scene", "flat", "--script",
         str(script), "--seconds", "4", "--hold", "60", "--json", str(summary)],
        env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 240
        while not summary.exists() and view.poll() is None and time.monotonic() < deadline:
            time.sleep(0.5)
        assert summary.exists(), f"view wrote no summary: {view.poll()} {view.stderr.read()}"
        time.sleep(2.0)  # the window draws the final frames of the hold
        shot = tmp_path / "screen.png"
        ImageGrab.grab(xdisplay=display).save(shot)
    finally:
        view.terminate()
        view.wait(timeout=30)
        xvfb.terminate()
        xvfb.wait(timeout=30)
    result = json.loads(summary.read_text())
    assert result["sim_time_s"] == pytest.approx(4.0, abs=0.01)
    assert not result["fell"]
    assert result["command"] == {"vx": 0.3, "vy": 0.0, "yaw_rate": 0.0, "gait": "trot"}
    # Trotting at 0.3 m/s from 1 s to 4 s: about 0.8 m forward along +x (the spawn heading).
    dx = result["true_position"][0] - result["spawn"][0]
    dy = result["true_position"][1] - result["spawn"][1]
    assert dx > 0.5 and abs(dy) < 0.2, result["true_position"]
    counts = result["overlay_counts"]
    assert counts["map"] > 50 and counts["contact"] == 4 and counts["plane"] == 1, counts
    assert _teal_pixels(shot) > 2000


def test_view_without_a_display_fails_with_a_message_naming_the_display():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([sys.executable, "-m", "proprio_safe.cli", "view", "--seconds", "1"],
                          env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert "no display" in done.stderr and "Xvfb" in done.stderr
