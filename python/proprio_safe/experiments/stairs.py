"""Stairs, blind: a flight of steps climbed up or down on the controller's own estimates.

:func:`stairs_scene` builds a straight flight parameterised by its rise (the built-in ``stairs``
scene is ``stairs_scene(0.10, "up")`` with a shorter approach); :func:`run_stairs` trots across
it at a constant speed and scores the walk from the simulator's truth: whether the robot fell,
whether it reached the far level, and how often a swing foot struck the terrain before its
scheduled touchdown (a scuff: the toe caught on a riser or a nose).

The map only knows where the feet have been, so the swing clearance (rust/src/swing/clearance.rs)
sees a step only after a foot has touched it; the early touchdown on a riser or a tread writes
the map (rust/src/terrain/step_update.rs) for the feet behind.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from ..config import ControllerConfig
from ..controller import Command, Controller
from ..route import Route, Segment
from ..sim import Go1Sim
from ..sim.scene import Scene, scene_from_dict
from .walk import run_walk

#: Trot in place before and after the crossing, s.
#: ``swing.clearance`` the stairs walks use when no configuration is given, m (the key is off,
#: 0, by default: docs/stairs.md).
STAIRS_CLEARANCE_M = 0.03
SETTLE_S = 1.0
#: Distance from the spawn to the first nose (up) or to the top nose (down), m.
APPROACH_M = 0.6
#: Flat length after the last step in the walking direction, m.
EXIT_M = 1.5
#: A foot touching the terrain within this fraction of its scheduled swing is a scuff.
SCUFF_PHASE = 0.6


def stairs_scene(
    rise_m: float, direction: str, *, steps: int = 8, run_m: float = 0.30, width_m: float = 1.6
) -> Scene:
    """A straight flight of ``steps`` steps of ``rise_m`` (m) and ``run_m`` (tread, m) along +x,
    ``width_m`` wide, with the robot spawned at the origin facing +x, :data:`APPROACH_M` before
    the flight:

    - ``"up"``: on the floor; the first nose is at x = APPROACH_M, the top landing
      (:data:`EXIT_M` long) at ``steps * rise_m``.
    - ``"down"``: on a landing ``steps * rise_m`` high; the top nose is at x = APPROACH_M and the
      floor continues after the last step.

    Raises:
        ValueError: a rise outside (0, 0.3] m, a run outside [0.2, 0.6] m, fewer than 1 step, or
            an unknown direction.
    """
    if direction not in ("up", "down"):
        raise ValueError(f"direction: {direction!r} (expected 'up' or 'down')")
    if not 0.0 < rise_m <= 0.3:
        raise ValueError(f"rise_m: expected a rise in (0, 0.3] m, got {rise_m!r}")
    if not 0.2 <= run_m <= 0.6:
        raise ValueError(f"run_m: expected a tread in [0.2, 0.6] m, got {run_m!r}")
    if steps < 1:
        raise ValueError(f"steps: expected at least 1 step, got {steps!r}")
    # Either way the flight has steps - 1 treads between the two levels (going up, the top
    # tread is the landing's start).
    length = (steps - 1) * run_m
    features: list[dict[str, Any]] = []
    if direction == "up":
        features.append({"kind": "stairs", "name": "flight", "start": [APPROACH_M, 0.0],
                         "heading_deg": 0.0, "width": width_m, "steps": steps, "rise": rise_m,
                         "run": run_m, "landing": EXIT_M})
    else:
        if steps > 1:
            # Ascending along -x from the bottom nose.
            features.append({"kind": "stairs", "name": "flight",
                             "start": [APPROACH_M + length, 0.0], "heading_deg": 180.0,
                             "width": width_m, "steps": steps - 1, "rise": rise_m,
                             "run": run_m, "landing": 0.0})
        # The top landing, from behind the spawn to the top nose.
        features.append({"kind": "box", "name": "landing", "center": [APPROACH_M - 1.0, 0.0],
                         "size": [2.0, width_m], "height": steps * rise_m})
    name = f"stairs_{direction}_{rise_m:g}"
    return scene_from_dict({
        "name": name, "friction": 1.0,
        "description": f"{steps} steps of {rise_m:g} m rise and {run_m:g} m run, walked "
                       f"{direction} along +x from the origin.",
        "spawn": {"x": 0.0, "y": 0.0, "yaw_deg": 0.0},
        "bounds": [-1.5, APPROACH_M + length + EXIT_M + 1.0, -1.5, 1.5],
        "feature": features,
    }, f"stairs {direction} {rise_m:g} m")


@dataclass
class StairsLog:
    """Per-tick hook of a stairs walk: truth foot contacts against the scheduled swing.

    A scuff is a swing foot that, after leaving the ground, touches the terrain again within
    :data:`SCUFF_PHASE` of its swing (counted once per swing).
    """

    swing_ticks: list[int] = field(default_factory=lambda: [0, 0, 0, 0])
    swing_length: list[int] = field(default_factory=lambda: [0, 0, 0, 0])
    airborne: list[bool] = field(default_factory=lambda: [False] * 4)
    scuffed: list[bool] = field(default_factory=lambda: [False] * 4)
    scuffs: int = 0
    scuffs_per_leg: list[int] = field(default_factory=lambda: [0, 0, 0, 0])
    status: dict[str, Any] = field(default_factory=dict)

    def __call__(self, sim: Go1Sim, controller: Controller) -> None:
        st = controller.status()
        swing = st.scheduled_swing
        contact = sim.truth().foot_contact
        for i in range(4):
            if not swing[i]:
                if self.swing_ticks[i]:
                    self.swing_length[i] = self.swing_ticks[i]
                self.swing_ticks[i] = 0
                self.airborne[i] = self.scuffed[i] = False
                continue
            self.swing_ticks[i] += 1
            if not contact[i]:
                self.airborne[i] = True
                continue
            # Until a whole swing has been seen, assume the trot's (about 75 ticks).
            length = self.swing_length[i] or 75
            if self.airborne[i] and not self.scuffed[i] and (
                    self.swing_ticks[i] <= SCUFF_PHASE * length):
                self.scuffed[i] = True
                self.scuffs += 1
                self.scuffs_per_leg[i] += 1
        self.status = {"swing_raises": st.swing_raises,
                       "swing_clearance_fallbacks": st.swing_clearance_fallbacks,
                       "step_touchdowns": st.step_touchdowns,
                       "ground_misses": st.ground_misses,
                       "ground_probes": st.ground_probes,
                       "steps_down_found": st.steps_down_found,
                       "plane_misfit_ticks": st.plane_misfit_ticks}


def stairs_config() -> ControllerConfig:
    """The default configuration with the swing clearance on (:data:`STAIRS_CLEARANCE_M`)."""
    cfg = ControllerConfig()
    return cfg.replace(swing=dataclasses.replace(cfg.swing, clearance=STAIRS_CLEARANCE_M))


def check_speed(speed: float) -> None:
    """Raises ValueError naming ``speed`` unless it is a stairs walking speed, (0, 1] m/s."""
    if not 0.0 < speed <= 1.0:
        raise ValueError(f"speed: expected a speed in (0, 1] m/s, got {speed!r}")


def run_stairs(
    direction: str, rise_m: float = 0.10, seed: int = 0, *, speed: float = 0.3,
    steps: int = 8, cbf: bool = False, config: Optional[ControllerConfig] = None,
) -> dict[str, Any]:
    """Trot across :func:`stairs_scene` (``direction``, ``rise_m``, ``steps``) at ``speed``
    (m/s) from the controller's estimates, for the flight plus 1 m beyond. ``cbf=False`` (the
    default) turns both CBFs of ``config`` off: the controller's own capability, as in the step
    capability measurement; ``cbf=True`` keeps ``config``'s safety settings (its preset decides
    whether a step is a hazard).

    Returns:
        ``direction``, ``rise_m``, ``seed``, ``speed_mps``, ``fell``, ``fell_at_s``, ``reached``
        (no fall and the trunk ended over the far level: beyond the last nose and, going up,
        above the top), ``final_position`` (truth, m), ``scuffs`` (swing feet that touched the
        terrain within :data:`SCUFF_PHASE` of their swing, count over the walk) and
        ``scuffs_per_leg`` (FR, FL, RR, RL), the status counters ``swing_raises``,
        ``swing_clearance_fallbacks``, ``step_touchdowns``, ``ground_misses``,
        ``ground_probes``, ``steps_down_found`` and ``plane_misfit_ticks`` at the end, and
        ``realtime_factor``.
    """
    check_speed(speed)
    cfg = config or stairs_config()
    if not cbf:
        cfg = cfg.replace(safety=dataclasses.replace(cfg.safety, global_cbf=False,
                                                     local_cbf=False))
    scene = stairs_scene(rise_m, direction, steps=steps)
    last_nose = APPROACH_M + (steps - 1) * 0.30
    distance = last_nose + 1.0
    route = Route((Segment(SETTLE_S, Command()), Segment(distance / speed, Command(vx=speed)),
                   Segment(SETTLE_S, Command())))
    log = StairsLog()
    r = run_walk(scene, route=route, seconds=route.duration, config=cfg, seed=seed,
                 frame_callback=log, frame_every=1)
    x, _, z = r["final_position"]
    top = steps * rise_m
    over = x > last_nose + 0.1 if direction == "down" else x > last_nose and z > top + 0.2
    return {"direction": direction, "rise_m": rise_m, "seed": seed, "speed_mps": speed,
            "fell": bool(r["fell"]), "fell_at_s": r["fell_at_s"],
            "reached": bool(over and not r["fell"]),
            "final_position": [float(v) for v in r["final_position"]],
            "scuffs": log.scuffs, "scuffs_per_leg": list(log.scuffs_per_leg),
            **log.status, "realtime_factor": r.get("realtime_factor")}


def stairs_table(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows (rise, direction) of :func:`run_stairs` results: seeds, falls, reached, max scuffs
    (and the ground misses summed, when the runs report them)."""
    rows: dict[tuple[float, str], list[dict[str, Any]]] = {}
    for r in runs:
        rows.setdefault((r["rise_m"], r["direction"]), []).append(r)
    out = []
    for (rise, direction), rs in sorted(rows.items()):
        out.append({"rise_m": rise, "direction": direction, "seeds": [r["seed"] for r in rs],
                    "fell": sum(r["fell"] for r in rs), "reached": sum(r["reached"] for r in rs),
                    "max_scuffs": int(np.max([r["scuffs"] for r in rs])),
                    "ground_misses": sum(r.get("ground_misses", 0) for r in rs)})
    return out


#: Seeds of the acceptance walks (8 x 0.10 m, each direction) and of the steeper stairs.
SEEDS = (1, 2, 3, 4, 5)
STEEP_RISES_M = (0.13, 0.15)
STEEP_SEEDS = (1, 2)


def run_stairs_experiment(
    *, cbf: bool = True, seeds: tuple[int, ...] = SEEDS,
    steep_rises_m: tuple[float, ...] = STEEP_RISES_M, steep_seeds: tuple[int, ...] = STEEP_SEEDS,
    config: Optional[ControllerConfig] = None,
) -> dict[str, Any]:
    """The stairs acceptance (issue 12): :func:`run_stairs` up and down 8 x 0.10 m for each of
    ``seeds``, and each of ``steep_rises_m`` (m) for ``steep_seeds``, at 0.3 m/s, with the CBFs of
    ``config`` (default :func:`stairs_config`: the default safety, ``measured`` preset) when
    ``cbf`` is true, without them otherwise.

    Returns:
        ``cbf``, ``runs`` (the :func:`run_stairs` results), ``table`` (:func:`stairs_table`) and
        ``acceptance``: ``no_fall_0.10`` (no fall in any 0.10 m walk) and ``reached_0.10``
        (every 0.10 m walk ended on the far level), each {value, target, op, passed}.
    """
    runs = [run_stairs(d, 0.10, s, cbf=cbf, config=config)
            for d in ("up", "down") for s in seeds]
    runs += [run_stairs(d, rise, s, cbf=cbf, config=config)
             for rise in steep_rises_m for d in ("up", "down") for s in steep_seeds]
    base = [r for r in runs if r["rise_m"] == 0.10]
    falls = sum(r["fell"] for r in base)
    reached = sum(r["reached"] for r in base)
    return {
        "cbf": cbf, "runs": runs, "table": stairs_table(runs),
        "acceptance": {
            "no_fall_0.10": {"value": falls, "target": 0, "op": "==", "passed": falls == 0},
            "reached_0.10": {"value": reached, "target": len(base), "op": "==",
                             "passed": reached == len(base)},
        },
    }


def format_table(results: dict[str, Any]) -> str:
    """A text table of :func:`run_stairs_experiment`: one row per rise and direction."""
    lines = [f"stairs, 8 steps at 0.3 m/s, CBFs {'on' if results['cbf'] else 'off'}",
             f"{'rise m':>7s} {'dir':>5s} {'seeds':>10s} {'fell':>5s} {'reached':>8s} "
             f"{'scuffs':>7s} {'misses':>7s}"]
    for row in results["table"]:
        seeds = ",".join(str(s) for s in row["seeds"])
        lines.append(f"{row['rise_m']:7.2f} {row['direction']:>5s} {seeds:>10s} "
                     f"{row['fell']:5d} {row['reached']:8d} {row['max_scuffs']:7d} "
                     f"{row['ground_misses']:7d}")
    for key, a in results["acceptance"].items():
        lines.append(f"{key}: {a['value']} (target {a['op']} {a['target']}) "
                     f"{'passed' if a['passed'] else 'FAILED'}")
    return "\n".join(lines)
