"""``proprio-safe scene list|render``: the built-in simulation scenes."""

from __future__ import annotations

import argparse
from typing import Any


def _cmd_list(args: argparse.Namespace) -> int:
    from ..sim.scene import list_scenes, load_scene

    for name in list_scenes():
        print(f"{name:16s} {load_scene(name).description}")
    return 0


def _cmd_render(args: argparse.Namespace) -> int:
    from ..sim.scene import load_scene
    from ..viz.scene_render import render_scene

    out = render_scene(load_scene(args.scene), args.out, width=args.width, height=args.height)
    print(f"wrote {out}")
    return 0


def register(subparsers: Any) -> None:
    """Adds ``scene list`` and ``scene render`` to the top-level sub-parsers."""
    scene = subparsers.add_parser("scene", help="list or render simulation scenes")
    scene_sub = scene.add_subparsers(dest="scene_command", metavar="ACTION")
    p = scene_sub.add_parser("list", help="list the built-in scenes")
    p.set_defaults(func=_cmd_list)
    p = scene_sub.add_parser("render", help="render a scene to a PNG, headless")
    p.add_argument("scene", help="built-in scene name or TOML scene file")
    p.add_argument("--out", required=True, help="output PNG file")
    p.add_argument("--width", type=int, default=960)
    p.add_argument("--height", type=int, default=540)
    p.set_defaults(func=_cmd_render)
