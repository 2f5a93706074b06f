"""The ``proprio-safe`` command line.

One module per command family (:mod:`.scene`, :mod:`.stand`, :mod:`.walk`, :mod:`.demo`,
:mod:`.view`, :mod:`.go1`, :mod:`.replay`, :mod:`.experiment`, :mod:`.reproduce`,
:mod:`.campaign`), each with ``register(subparsers)`` that adds its parser and sets ``func``
to its handler; argument types and options shared between them are in :mod:`.args`. Each
sub-command is a thin layer over a library function; results that a script may want are
written as strict JSON (``--json FILE``, :mod:`proprio_safe.jsonio`) and summarised on stdout.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Sequence

from . import campaign, demo, experiment, go1, replay, reproduce, scene, stand, view, walk
from .version import add_version_option

#: The command modules in the order of ``proprio-safe --help``.
COMMAND_MODULES = (scene, stand, walk, demo, go1, replay, view, experiment, reproduce, campaign)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``proprio-safe`` (exposed for tests and docs)."""
    parser = argparse.ArgumentParser(
        prog="proprio-safe",
        description="Terrain-aware safe locomotion for the Unitree Go1 from proprioception.",
    )
    add_version_option(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in COMMAND_MODULES:
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version and argparse's usage errors (code 2)
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args))
    except (ValueError, OSError) as e:
        print(f"proprio-safe: error: {e}", file=sys.stderr)
        return 2
