"""``proprio-safe --version``: the package version and the core's build on one line."""

from __future__ import annotations

import argparse
from typing import Any, Optional


def version_text() -> str:
    """``proprio-safe VERSION`` and the core's build (target triple, cargo profile, features)."""
    from .. import __version__
    from .._core import __build__

    features = __build__["features"] or "none"
    return (f"proprio-safe {__version__} (core {__build__['version']}, "
            f"{__build__['target']}, {__build__['profile']}, features: {features})")


class VersionAction(argparse.Action):
    """``--version``: prints :func:`version_text` on one line (argparse's own version action
    wraps it at the terminal width) and exits 0."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS,
                 default: str = argparse.SUPPRESS, help: Optional[str] = None) -> None:
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: Optional[str] = None) -> None:
        print(version_text())
        parser.exit(0)


def add_version_option(parser: argparse.ArgumentParser) -> None:
    """Adds ``--version`` to the top-level parser."""
    parser.add_argument("--version", action=VersionAction,
                        help="print the version and the core's build, then exit")
