"""``proprio-safe stand``: hold the standing pose with joint PD in MuJoCo."""

from __future__ import annotations

import argparse
from typing import Any

from ..jsonio import dumps, write_json
from .args import add_json_option, add_model_option, add_scene_option, positive_seconds


def _cmd_stand(args: argparse.Namespace) -> int:
    from ..sim.stand import run_stand

    result = run_stand(
        scene=args.scene, seconds=args.seconds, seed=args.seed, model_path=args.model
    )
    if args.json:
        write_json(args.json, result, non_finite="null")
    print(dumps(result, non_finite="null"))
    return 1 if result["fell"] else 0


def register(subparsers: Any) -> None:
    """Adds ``stand`` to the top-level sub-parsers."""
    p = subparsers.add_parser("stand", help="hold the standing pose with joint PD in MuJoCo")
    add_scene_option(p)
    p.add_argument("--seconds", type=positive_seconds, default=10.0,
                   help="simulated time, s (default 10)")
    p.add_argument("--seed", type=int, default=0)
    add_model_option(p)
    add_json_option(p)
    p.set_defaults(func=_cmd_stand)
