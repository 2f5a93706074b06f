"""Closed-loop walks are a function of their seed, and the lean simulator tick (motor law, sensor
model and contact tests in the core, scoring over all samples at the end) did not change them.

The pinned outcomes were recorded with the adapter and scorer before that change (main at
a21bb6c: numpy motor law per substep, numpy sensor model, per-sample scoring); on the machine
that recorded them they match exactly, the tolerance only absorbs floating-point differences
between platforms.
"""

from __future__ import annotations

import pytest

from proprio_safe.controller import Command
from proprio_safe.experiments.walk import run_walk
from proprio_safe.sim.sensors import sensor_preset

# scene, forward speed m/s, seconds, seed, sensor preset -> fell, final trunk position (m)
PINNED = {
    ("flat", 0.5, 3.0, 0, "ideal"): (
        False, [1.353026315646657, 0.003840175844557694, 0.2757097638231017]),
    ("paper_slopes", 0.4, 3.0, 1, "ideal"): (
        False, [1.1016031389103198, 0.0030837241491721316, 0.2761676478382818]),
    ("cliff", 0.4, 3.0, 2, "ideal"): (
        False, [2.496309049355031, -1.889656627883549, 0.27685107456234537]),
    ("paper_slopes", 0.4, 2.0, 3, "realistic"): (
        False, [0.7039699061747904, 0.006127260747757449, 0.2770475687040077]),
}


@pytest.mark.parametrize("case", list(PINNED), ids=lambda c: f"{c[0]}-seed{c[3]}-{c[4]}")
def test_seeded_walk_ends_where_the_walk_recorded_before_the_lean_tick_ended(case):
    scene, vx, seconds, seed, sensors = case
    fell, final = PINNED[case]
    r = run_walk(scene, command=Command(vx=vx), seconds=seconds, seed=seed,
                 sensors=sensor_preset(sensors))
    assert r["fell"] is fell
    assert r["final_position"] == pytest.approx(final, rel=1e-12, abs=1e-12)
    assert r["sim_time_s"] == pytest.approx(seconds)
