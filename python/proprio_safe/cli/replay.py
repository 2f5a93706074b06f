"""``proprio-safe replay``: re-run the estimation offline over a Go1 runner log."""

from __future__ import annotations

import argparse
from typing import Any


def _cmd_replay(args: argparse.Namespace) -> int:
    from ..go1.logs.replay import main_replay

    main_replay(args.log, args.out)
    return 0


def register(subparsers: Any) -> None:
    """Adds ``replay`` to the top-level sub-parsers."""
    p = subparsers.add_parser("replay", help="re-run the estimation offline over a runner log")
    p.add_argument("log", help="a runner log (proprio-safe go1 run --log)")
    p.add_argument("--out", default=None, help="output folder (default: LOG_replay)")
    p.set_defaults(func=_cmd_replay)
