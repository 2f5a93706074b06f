"""``proprio-safe demo``: a trot across the paper's slope course (video, plot and JSON), or with
``--safety`` the paper's safety experiment on the cliff."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..jsonio import dumps
from .args import positive_seconds
from .walk import add_quiet_option, add_state_option, run_walk_outputs, summary

#: The demo: a trot at 0.4 m/s across the paper's slope course (about 8.6 m long).
DEMO_SCENE = "paper_slopes"
DEMO_COMMAND = (0.4, 0.0, 0.0)
#: Long enough to cross the whole course and stop on the flat ground beyond it, s.
DEMO_SECONDS = 25.0


def _cmd_safety_demo(args: argparse.Namespace) -> int:
    from ..experiments.safety import run_safety_demo

    out = Path(args.out if args.out != "out/demo" else "out/safety_demo")
    files = run_safety_demo(out, seed=0, video=not args.no_video)
    data = json.loads(Path(files["json"]).read_text())
    for name in ("with_cbf", "without_cbf"):
        run = data[name]
        safety = dumps(run["safety"], non_finite="null", indent=None)
        print(f"{name:12s} fell={run['fell']!s:5s} safety={safety}")
    print(f"safety demo files in {out}:")
    for path in files.values():
        if path is not None:
            print(f"  {path}")
    return 1 if data["with_cbf"]["fell"] else 0


def _cmd_demo(args: argparse.Namespace) -> int:
    if args.safety:
        return _cmd_safety_demo(args)
    out = Path(args.out)
    walk_args = argparse.Namespace(
        scene=DEMO_SCENE, command=DEMO_COMMAND, gait=None, body_height=None, route=None,
        config=None, model=None, seed=0, state=args.state, seconds=args.seconds,
    )
    paths = {
        "json": out / "demo.json",
        "plot": out / "demo.png",
        "video": None if args.no_video else out / "demo.mp4",
    }
    result = run_walk_outputs(
        walk_args,
        json_path=str(paths["json"]),
        video_path=str(paths["video"]) if paths["video"] else None,
        plot_path=str(paths["plot"]),
        progress_label=f"demo on {DEMO_SCENE}",
        quiet=args.quiet,
    )
    print(summary(result))
    print(f"demo files in {out}:")
    for path in paths.values():
        if path is not None:
            print(f"  {path}")
    return 1 if result["fell"] else 0


def register(subparsers: Any) -> None:
    """Adds ``demo`` to the top-level sub-parsers."""
    p = subparsers.add_parser("demo", help=f"walk across {DEMO_SCENE}; write video, plot and JSON")
    add_quiet_option(p)
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--seconds", type=positive_seconds, default=DEMO_SECONDS,
                   help=f"simulated time, s (default {DEMO_SECONDS:g})")
    add_state_option(p)
    p.add_argument("--no-video", action="store_true", help="skip the MP4 (faster)")
    p.add_argument("--safety", action="store_true",
                   help="the paper's safety experiment on cliff, with and without CBFs "
                   "(default folder out/safety_demo)")
    p.set_defaults(func=_cmd_demo)
