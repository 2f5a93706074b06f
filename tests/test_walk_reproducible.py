"""Closed-loop walks are a function of their seed: the simulator's kernels (motor law, sensor
model and contact tests in the core), the sensor faults and the controller draw nothing that
the seed does not fix, so the same walk run twice ends at the same point bit for bit.

When the lean simulator tick landed, these walks were checked against the previous numpy
adapter (main at a21bb6c) and matched exactly; the kernels' own equality with the numpy
formulas is pinned in tests/test_go1sim.py.
"""

from __future__ import annotations

import pytest

from proprio_safe.controller import Command
from proprio_safe.experiments.walk import run_walk
from proprio_safe.sim.sensors import sensor_preset

# scene, forward speed m/s, seconds, seed, sensor preset
CASES = [
    ("flat", 0.5, 2.0, 0, "ideal"),
    ("paper_slopes", 0.4, 2.0, 3, "realistic"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c[0]}-seed{c[3]}-{c[4]}")
def test_seeded_walk_run_twice_ends_at_the_same_point_bit_for_bit(case):
    scene, vx, seconds, seed, sensors = case
    runs = [run_walk(scene, command=Command(vx=vx), seconds=seconds, seed=seed,
                     sensors=sensor_preset(sensors)) for _ in range(2)]
    assert [r["fell"] for r in runs] == [False, False]
    assert runs[0]["final_position"] == runs[1]["final_position"]
    assert runs[0]["sim_time_s"] == pytest.approx(seconds)
    # it walked: about vx * (seconds - the start-up) forward
    assert runs[0]["final_position"][0] > 0.5 * vx * seconds
