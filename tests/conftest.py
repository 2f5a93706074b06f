"""Shared test setup: headless MuJoCo rendering (EGL) unless the caller chose a backend, and
walks recorded once per session and scored by several tests."""

from __future__ import annotations

import os
from typing import Any

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")


# ---- walks shared between test files -----------------------------------------------------------
@pytest.fixture(scope="session")
def paper_slopes_walk() -> dict[str, Any]:
    """The seeded 0.4 m/s trot over paper_slopes (seed 4, 22 s, default configuration: Table I
    CBFs on), as ``run_walk`` returns it, plus ``x_after_20_s``: the trunk's x (m) after the
    first 20 s. The locomotion test scores the first 20 s, the no-invented-hazard test all 22 s.
    """
    from proprio_safe.controller import Command
    from proprio_safe.experiments.walk import run_walk

    ticks = {"n": 0}
    at_20_s: dict[str, float] = {}

    def after_tick(sim: Any, _controller: Any) -> None:
        ticks["n"] += 1
        if ticks["n"] == 10000:  # 20 s of 2 ms ticks done
            at_20_s["x"] = float(sim.base_truth()[0][0])

    result = run_walk("paper_slopes", command=Command(vx=0.4), seconds=22.0, seed=4,
                      frame_callback=after_tick, frame_every=1)
    result["x_after_20_s"] = at_20_s.get("x", float("nan"))
    return result
