"""The locomotion acceptance walks of issue 3 and the cliff runs of issue 5, with their bounds.

One place for the walk list and the numbers that score it, shared by the closed-loop tests
(tests/test_locomotion.py, tests/test_safety.py) and by experiments that re-run the whole set
under other conditions (:mod:`~proprio_safe.experiments.latency`). A score is a dict of named
checks, each ``{"value", "target", "op", "passed"}``, as the other experiments report them.

Walks (every one seeded, on the controller's own estimates, scored from the simulator's truth):

- flat ground, 20 s, each of :data:`FLAT_COMMANDS`: no fall, body-frame mean velocity within
  :func:`close` of the command, mean trunk height within :data:`HEIGHT_TOL_M` of the commanded
  one, torques within the motor limits;
- ramps of 10, 15 and 20 deg at 0.4 m/s, 27 s: no fall, past :data:`RAMP_MIN_FINAL_X_M`, mean vx
  close to the along-slope speed of the 10 deg ramp (the tests' figure for all three);
- paper_slopes and unstructured at 0.4 m/s, 20 s: no fall, past :data:`ROUGH_MIN_FINAL_X_M`;
- a foreign Go1 MJCF on flat ground at 0.4 m/s, 12 s: no fall, mean vx close to the command.

Cliff (paper Sec. V-D, :func:`~proprio_safe.experiments.safety.run_cliff` with CBFs on):
:data:`CLIFF_RUNS`, scored by :func:`score_cliff` with the bounds of
:mod:`~proprio_safe.experiments.safety`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from ..controller import Command
from ..lowlevel import TORQUE_LIMITS
from .safety import (
    MAX_LEFT_FINAL_MARGIN_M,
    MIN_HAZARD_FRACTION,
    MIN_LEFT_PROGRESS_M,
    MIN_MARGIN_M,
    STOPPED_MPS,
)

#: Commanded trunk height, m (Command's default).
BODY_HEIGHT_M = Command().body_height
#: Largest |mean trunk height - commanded| on flat ground, m.
HEIGHT_TOL_M = 0.02
#: Velocity tracking: within this fraction of the command or VELOCITY_ABS_TOL, the larger.
VELOCITY_REL_TOL = 0.1
#: Velocity tracking floor, m/s or rad/s.
VELOCITY_ABS_TOL = 0.05

#: Flat-ground commands (vx m/s, vy m/s, yaw rate rad/s).
FLAT_COMMANDS: dict[str, tuple[float, float, float]] = {
    "in_place": (0.0, 0.0, 0.0),
    "forward_0.5": (0.5, 0.0, 0.0),
    "forward_1.0": (1.0, 0.0, 0.0),
    "backward_0.3": (-0.3, 0.0, 0.0),
    "lateral_0.3": (0.0, 0.3, 0.0),
    "yaw_1.0": (0.0, 0.0, 1.0),
}
FLAT_SECONDS = 20.0
FLAT_SEED = 1

RAMP_SCENES = ("ramp10", "ramp15", "ramp20")
RAMP_SPEED_MPS = 0.4
RAMP_SECONDS = 27.0
RAMP_SEED = 3
#: The ramps rise from x = 1.5 m and are back at the floor from x = 9.5 m: past it, m.
RAMP_MIN_FINAL_X_M = 9.8
#: Expected mean vx on every ramp: the commanded speed along a 10 deg slope, m/s.
RAMP_EXPECTED_VX_MPS = RAMP_SPEED_MPS * math.cos(math.radians(10))

ROUGH_SCENES = ("paper_slopes", "unstructured")
ROUGH_SPEED_MPS = 0.4
ROUGH_SECONDS = 20.0
ROUGH_SEED = 4
#: Trunk x after the rough-terrain walks, at least, m.
ROUGH_MIN_FINAL_X_M = 6.0

FOREIGN_SPEED_MPS = 0.4
FOREIGN_SECONDS = 12.0
FOREIGN_SEED = 5

#: Ten seeded cliff runs, the approach headings (deg from the edge normal) cycling -30, 0, +30.
CLIFF_RUNS: list[tuple[int, float]] = [(seed, (-30.0, 0.0, 30.0)[seed % 3]) for seed in range(10)]


def close(measured: float, commanded: float) -> bool:
    """Within VELOCITY_REL_TOL of the command or VELOCITY_ABS_TOL, whichever is larger."""
    return abs(measured - commanded) <= max(VELOCITY_REL_TOL * abs(commanded), VELOCITY_ABS_TOL)


@dataclass(frozen=True)
class WalkCase:
    """One acceptance walk: ``run_walk(scene, command=Command(vx, vy, yaw_rate), seconds,
    seed, model_path)``; ``foreign`` walks take the foreign MJCF as ``model_path``. ``kind``
    selects the checks: "flat", "ramp", "rough" or "foreign"."""

    name: str
    kind: str
    scene: str
    command: tuple[float, float, float]
    seconds: float
    seed: int

    @property
    def foreign(self) -> bool:
        return self.kind == "foreign"


#: Every locomotion acceptance walk of issue 3.
LOCOMOTION_WALKS: tuple[WalkCase, ...] = (
    *(WalkCase(f"flat {n}", "flat", "flat", c, FLAT_SECONDS, FLAT_SEED)
      for n, c in FLAT_COMMANDS.items()),
    *(WalkCase(s, "ramp", s, (RAMP_SPEED_MPS, 0.0, 0.0), RAMP_SECONDS, RAMP_SEED)
      for s in RAMP_SCENES),
    *(WalkCase(s, "rough", s, (ROUGH_SPEED_MPS, 0.0, 0.0), ROUGH_SECONDS, ROUGH_SEED)
      for s in ROUGH_SCENES),
    WalkCase("foreign model", "foreign", "flat", (FOREIGN_SPEED_MPS, 0.0, 0.0), FOREIGN_SECONDS,
             FOREIGN_SEED),
)


def _check(value: Any, target: Any, op: str, passed: bool) -> dict[str, Any]:
    return {"value": value, "target": target, "op": op, "passed": bool(passed)}


def _no_fall(result: dict[str, Any]) -> dict[str, Any]:
    return _check(result["fell_at_s"], None, "==", not result["fell"])


def _velocity(result: dict[str, Any], key: str, want: float) -> dict[str, Any]:
    v = float(result["mean_velocity"][key])
    tol = max(VELOCITY_REL_TOL * abs(want), VELOCITY_ABS_TOL)
    return _check(v, [want - tol, want + tol], "in", math.isfinite(v) and close(v, want))


def score_walk(case: WalkCase, result: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The checks of issue 3 on one ``run_walk`` result of ``case`` (see the module docs)."""
    out = {"no_fall": _no_fall(result)}
    x_final = float(result["final_position"][0])
    if case.kind == "flat":
        for key, want in zip(("vx", "vy", "wz"), case.command):
            out[f"mean_{key}"] = _velocity(result, key, want)
        height = float(result["base_height_mean_m"])
        out["trunk_height_error_m"] = _check(
            height - BODY_HEIGHT_M, HEIGHT_TOL_M, "|x| <=",
            math.isfinite(height) and abs(height - BODY_HEIGHT_M) <= HEIGHT_TOL_M)
        limit = float(np.max(TORQUE_LIMITS))
        torque = float(result["max_abs_torque_nm"])
        out["max_abs_torque_nm"] = _check(torque, limit, "<=", torque <= limit + 1e-9)
    elif case.kind == "ramp":
        out["final_x_m"] = _check(x_final, RAMP_MIN_FINAL_X_M, ">", x_final > RAMP_MIN_FINAL_X_M)
        out["mean_vx"] = _velocity(result, "vx", RAMP_EXPECTED_VX_MPS)
    elif case.kind == "rough":
        out["final_x_m"] = _check(x_final, ROUGH_MIN_FINAL_X_M, ">",
                                  x_final > ROUGH_MIN_FINAL_X_M)
    elif case.kind == "foreign":
        out["mean_vx"] = _velocity(result, "vx", case.command[0])
    else:
        raise ValueError(f"case.kind: {case.kind!r} (expected flat, ramp, rough or foreign)")
    return out


def score_cliff(result: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The checks of issue 5 on one ``run_cliff(cbf=True)`` result: no fall; on the approach
    the hazard found, the trunk and the front feet kept off the front edge, stopped; then moved
    left along it, kept off both edges and stopped near the left one; the walk JSON's margin
    agrees. Margins are signed distances to the edges, positive on the plateau side, m."""
    cliff = result["cliff"]
    approach: Optional[dict[str, Any]] = cliff.get("approach")
    left: Optional[dict[str, Any]] = cliff.get("left")
    out = {"no_fall": _no_fall(result)}
    if not approach or not left:  # a phase never reached: the fall check already fails
        return out
    a_haz = float(approach["hazard_fraction"])
    out["approach_hazard_fraction"] = _check(a_haz, MIN_HAZARD_FRACTION, ">",
                                             a_haz > MIN_HAZARD_FRACTION)
    for phase, block in (("approach", approach), ("left", left)):
        m = float(block["min_margin_to_edge_m"])
        out[f"{phase}_min_margin_m"] = _check(m, MIN_MARGIN_M, ">=", m >= MIN_MARGIN_M)
    foot = float(approach["min_foot_margin_front_m"])
    out["approach_min_foot_margin_m"] = _check(foot, 0.0, ">=", foot >= 0.0)
    left_foot = min(float(left["min_foot_margin_front_m"]), float(left["min_foot_margin_left_m"]))
    out["left_min_foot_margin_m"] = _check(left_foot, 0.0, ">=", left_foot >= 0.0)
    for phase, block in (("approach", approach), ("left", left)):
        s = float(block["final_speed_mps"])
        out[f"{phase}_final_speed_mps"] = _check(s, STOPPED_MPS, "<", s < STOPPED_MPS)
    progress = float(left["final_xy"][1] - left["start_xy"][1])
    out["left_progress_m"] = _check(progress, MIN_LEFT_PROGRESS_M, ">",
                                    progress > MIN_LEFT_PROGRESS_M)
    final_left = float(left["final_margin_left_m"])
    out["left_final_margin_m"] = _check(final_left, MAX_LEFT_FINAL_MARGIN_M, "<=",
                                        final_left <= MAX_LEFT_FINAL_MARGIN_M)
    walk_margin = float(result["safety"]["min_margin_to_edge_m"])
    out["walk_min_margin_m"] = _check(walk_margin, MIN_MARGIN_M, ">=", walk_margin >= MIN_MARGIN_M)
    out["hazard_detected"] = _check(bool(result["safety"]["hazard_detected"]), True, "==",
                                    bool(result["safety"]["hazard_detected"]))
    return out
