"""Closed-loop real-time factor of `walk`: MuJoCo simulation + the controller on one core.

Prints a table and writes JSON (``--json PATH``). Target: real-time factor >= 5x.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
from pathlib import Path

from proprio_safe.config import ControllerConfig
from proprio_safe.controller import Command
from proprio_safe.experiments.walk import run_walk

CASES = (
    ("flat", Command(vx=0.5), "estimate"),
    ("flat", Command(vx=0.5), "truth"),
    ("paper_slopes", Command(vx=0.4), "estimate"),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--json", default="target/bench/walk.json")
    args = parser.parse_args()
    rows = []
    print(
        f"{'scene':14s} {'state':9s} {'sim s':>6s} {'RTF':>6s} "
        f"{'MPC med ms':>11s} {'MPC p99 ms':>11s}"
    )
    for scene, cmd, source in CASES:
        r = run_walk(
            scene, command=cmd, seconds=args.seconds, config=ControllerConfig(state_source=source)
        )
        row = {
            "scene": scene,
            "state_source": source,
            "sim_time_s": r["sim_time_s"],
            "realtime_factor": r["realtime_factor"],
            "mpc_solve_ms": r["mpc_solve_ms"],
            "fell": r["fell"],
        }
        rows.append(row)
        print(
            f"{scene:14s} {source:9s} {r['sim_time_s']:6.1f} {r['realtime_factor']:6.2f} "
            f"{r['mpc_solve_ms']['median']:11.3f} {r['mpc_solve_ms']['p99']:11.3f}"
        )
    print("target: real-time factor >= 5x (one core; other load on the machine lowers it)")
    out = {
        "bench": "walk_realtime_factor",
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
        "rows": rows,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
