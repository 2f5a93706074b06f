"""``proprio-safe view``: the live viewer's command line (:mod:`proprio_safe.viewer`)."""

from __future__ import annotations

import argparse
import math
import textwrap
from pathlib import Path
from typing import Any

from ..jsonio import dumps
from ..viewer.keys import KEY_HELP, KEY_NAMES
from .args import nonnegative_seconds, positive_seconds


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.01 <= value <= 10.0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a speed in [0.01, 10] (1 = real time)")
    return value


def _epilog() -> str:
    keys = "\n".join(f"  {k:14s} {a}" for k, a in KEY_HELP)
    return (
        "keys (also shown in the window):\n" + keys + "\n\n" + textwrap.fill(
        "overlays: estimated map cells coloured by height (violet low .. yellow high; unknown "
        "cells not drawn; red: drop hazard), support plane patch (blue), hazard S (red sphere), "
        "S' (orange) and the global CBF boundary (yellow line), estimated feet (green in "
        "contact) with the MPC forces (blue arrows), estimated trunk (translucent blue box) and "
        "its error to the true trunk (magenta line).", 79) + "\n\n"
        + textwrap.fill("script lines: SECONDS KEY (simulated time); keys: "
                        + " ".join(sorted(KEY_NAMES)), 79)
    )


def register(subparsers: Any) -> None:
    """Adds the ``view`` command to ``subparsers`` (of ``proprio-safe``'s parser)."""
    p = subparsers.add_parser(
        "view", help="live MuJoCo viewer with keyboard teleop and estimate overlays",
        description="Walk the Go1 in MuJoCo's viewer from the keyboard and see what the "
        "controller believes: its map, support plane, hazard and CBF boundary, contacts and "
        "forces, and its trunk estimate. Needs a display (or Xvfb).",
        epilog=_epilog(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene", default="flat", help="built-in scene name or TOML scene file")
    p.add_argument("--model", default=None, help="another Go1 MJCF with the standard names")
    p.add_argument("--config", default=None, help="controller configuration TOML")
    p.add_argument("--state", choices=("estimate", "truth"), default=None,
                   help="base state source (default: the configuration's, 'estimate')")
    p.add_argument("--speed", type=_speed, default=1.0,
                   help="simulated seconds per wall second (default 1: real time)")
    p.add_argument("--record", default=None, metavar="FILE.mp4",
                   help="also write what is shown to this MP4")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    p.add_argument("--script", default=None,
                   help="timed key presses, one 'SECONDS KEY' a line (see below)")
    p.add_argument("--seconds", type=positive_seconds, default=None,
                   help="stop after this simulated time (default: run until the window closes)")
    p.add_argument("--hold", type=nonnegative_seconds, default=0.0,
                   help="with --seconds: keep the window open this many wall s after the end")
    p.add_argument("--json", default=None, help="write a summary of the run here at its end")
    p.set_defaults(func=_cmd_view)


def _cmd_view(args: argparse.Namespace) -> int:
    from ..config import ControllerConfig, load_config
    from ..sim.scene import SceneError, load_scene
    from ..viewer.app import ViewOptions, run_view
    from ..viewer.keys import load_script
    from ..viewer.session import Session

    try:
        scene = load_scene(args.scene)
    except SceneError as e:
        raise ValueError(f"--scene: {e}") from None
    try:
        config = load_config(args.config) if args.config else ControllerConfig()
        if args.state is not None:
            config = config.replace(state_source=args.state)
    except ValueError as e:
        raise ValueError(f"--config: {e}") from None
    if args.model is not None and not Path(args.model).is_file():
        raise ValueError(f"--model: {args.model!r}: no such MJCF file")
    if args.record is not None and Path(args.record).suffix.lower() != ".mp4":
        raise ValueError(f"--record: {args.record!r}: expected a .mp4 file name")
    script = []
    if args.script is not None:
        try:
            script = load_script(args.script)
        except ValueError as e:
            raise ValueError(f"--script: {e}") from None
    session = Session(scene, config, model_path=args.model, seed=args.seed)
    options = ViewOptions(speed=args.speed, script=script, seconds=args.seconds,
                          hold_s=args.hold, json_path=args.json, record_path=args.record)
    try:
        summary = run_view(session, options)
    except RuntimeError as e:
        raise ValueError(str(e)) from None
    print(dumps({k: summary[k] for k in ("scene", "sim_time_s", "fell", "true_position")},
                indent=None))
    if args.record:
        print(f"wrote {args.record}")
    return 1 if summary["fell"] else 0
