"""The ``proprio-safe`` command line.

Each sub-command is a thin layer over a library function; results that a script may want are
written as JSON (``--json FILE``) and summarised on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any, Sequence


def _write_json(path: str | None, data: dict[str, Any]) -> None:
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        Path(path).write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def _cmd_scene_list(args: argparse.Namespace) -> int:
    from .sim.scene import list_scenes, load_scene

    for name in list_scenes():
        print(f"{name:16s} {load_scene(name).description}")
    return 0


def _cmd_scene_render(args: argparse.Namespace) -> int:
    from .sim.scene import load_scene
    from .viz.scene_render import render_scene

    out = render_scene(load_scene(args.scene), args.out, width=args.width, height=args.height)
    print(f"wrote {out}")
    return 0


def _cmd_stand(args: argparse.Namespace) -> int:
    from .sim.stand import run_stand

    result = run_stand(
        scene=args.scene, seconds=args.seconds, seed=args.seed, model_path=args.model
    )
    _write_json(args.json, result)
    print(json.dumps(result, indent=2, sort_keys=True))
    return 1 if result["fell"] else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``proprio-safe`` (exposed for tests and docs)."""
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="proprio-safe",
        description="Terrain-aware safe locomotion for the Unitree Go1 from proprioception.",
    )
    parser.add_argument("--version", action="version", version=f"proprio-safe {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    scene = sub.add_parser("scene", help="list or render simulation scenes")
    scene_sub = scene.add_subparsers(dest="scene_command", metavar="ACTION")
    p = scene_sub.add_parser("list", help="list the built-in scenes")
    p.set_defaults(func=_cmd_scene_list)
    p = scene_sub.add_parser("render", help="render a scene to a PNG, headless")
    p.add_argument("scene", help="built-in scene name or TOML scene file")
    p.add_argument("--out", required=True, help="output PNG file")
    p.add_argument("--width", type=int, default=960)
    p.add_argument("--height", type=int, default=540)
    p.set_defaults(func=_cmd_scene_render)

    p = sub.add_parser("stand", help="hold the standing pose with joint PD in MuJoCo")
    p.add_argument("--scene", default="flat", help="built-in scene name or TOML scene file")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--model", default=None, help="another Go1 MJCF with the standard names")
    p.add_argument("--json", default=None, help="write the result as JSON to this file")
    p.set_defaults(func=_cmd_stand)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args))
    except (ValueError, OSError) as e:
        print(f"proprio-safe: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
