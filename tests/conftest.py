"""Shared test setup: headless MuJoCo rendering (EGL) unless the caller chose a backend; walks
recorded once per session and scored by several tests; grouping for parallel runs (pytest-xdist,
``-n 2 --dist loadgroup`` in pyproject.toml).

Parallel runs: tests that share a module- or session-scoped fixture of the test suite are put in
one ``xdist_group`` (so an expensive recording runs once, on one worker), and the real-time
tests of the onboard runner and the emulator are put in one group so that at most one of them
runs at a time.
"""

from __future__ import annotations

import os
from typing import Any

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")

#: Test files whose loops run against the wall clock: run one at a time (one xdist group).
REALTIME_FILES = ("test_go1_runner.py", "test_go1_emulator.py")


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


# ---- parallel runs -----------------------------------------------------------------------------
def _shared_fixtures(item: pytest.Item) -> list[str]:
    """Module- and session-scoped fixtures of the test suite (not of pytest or plugins) that
    ``item`` uses, as unique keys."""
    info = getattr(item, "_fixtureinfo", None)
    if info is None:
        return []
    keys = []
    for name, defs in info.name2fixturedefs.items():
        fixturedef = defs[-1]
        if fixturedef.scope not in ("module", "session") or not fixturedef.baseid:
            continue
        where = item.module.__name__ if fixturedef.scope == "module" else "session"
        keys.append(f"{where}::{name}")
    return keys


def pytest_configure(config: pytest.Config) -> None:
    # also known without pytest-xdist (then the groups have no effect)
    config.addinivalue_line("markers", "xdist_group(name): run the group's tests on one worker")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Put the tests linked by shared fixtures (transitively) in one xdist group each, and the
    real-time test files in one group."""
    parent: dict[str, str] = {}

    def find(key: str) -> str:
        while parent.setdefault(key, key) != key:
            parent[key] = parent[parent[key]]
            key = parent[key]
        return key

    item_keys = []
    for item in items:
        keys = _shared_fixtures(item)
        if item.path.name in REALTIME_FILES:
            keys.append("realtime")
        for key in keys[1:]:
            parent[find(key)] = find(keys[0])
        item_keys.append(keys)
    for item, keys in zip(items, item_keys):
        if keys:
            item.add_marker(pytest.mark.xdist_group(find(keys[0]).replace("::", "-")))
