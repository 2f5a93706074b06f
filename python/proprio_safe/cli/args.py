"""Argument types and options shared by the command modules, each defined once.

An argparse ``type`` raises :class:`argparse.ArgumentTypeError`; argparse then names the
argument (``argument --seconds: 'inf' is not a duration > 0 in s``) and exits with code 2.
Checks that need several arguments raise :class:`UsageError`, which names the argument too.
"""

from __future__ import annotations

import argparse
import math

from ..errors import ProprioSafeError


class UsageError(ProprioSafeError, ValueError):
    """A command-line argument was malformed or inconsistent; the message names it."""

    def __init__(self, arg: str, message: str) -> None:
        super().__init__(f"{arg}: {message}")


def command_triple(text: str) -> tuple[float, float, float]:
    """argparse type of ``--command VX,VY,WZ`` (m/s, m/s, rad/s; finite)."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not VX,VY,WZ (three finite numbers: m/s, m/s, rad/s)"
        )
    return values[0], values[1], values[2]


def _duration(text: str, *, zero_ok: bool) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and (value >= 0 if zero_ok else value > 0)):
        bound = ">= 0" if zero_ok else "> 0"
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite duration {bound} in s")
    return value


def positive_seconds(text: str) -> float:
    """argparse type of a duration (s, finite, > 0); "no limit" is the option's absence."""
    return _duration(text, zero_ok=False)


def nonnegative_seconds(text: str) -> float:
    """argparse type of a duration that may be zero (s, finite, >= 0)."""
    return _duration(text, zero_ok=True)


def positive_int(text: str) -> int:
    """argparse type of a count (an integer >= 1)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 1")
    return value


def add_scene_option(parser: argparse.ArgumentParser) -> None:
    """``--scene`` (default ``flat``): a built-in scene name or a TOML scene file."""
    parser.add_argument("--scene", default="flat", help="built-in scene name or TOML scene file")


def add_model_option(parser: argparse.ArgumentParser) -> None:
    """``--model``: another Go1 MJCF with the standard body, joint and sensor names."""
    parser.add_argument("--model", default=None,
                        help="another Go1 MJCF with the standard names")


def add_json_option(parser: argparse.ArgumentParser, what: str = "the result") -> None:
    """``--json FILE``: where the command writes ``what`` as strict JSON."""
    parser.add_argument("--json", default=None, help=f"write {what} as JSON to this file")


def sensors_preset(text: str) -> str:
    """argparse type of ``--sensors NAME``: a simulated sensor preset, one of
    :data:`proprio_safe.sim.SENSOR_PRESETS` (``ideal``: the paper's noise model, no faults;
    ``realistic``: every fault of a real Go1, docs/sensors.md)."""
    from ..sim.sensors import SENSOR_PRESETS

    if text not in SENSOR_PRESETS:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a sensor preset (expected one of {', '.join(SENSOR_PRESETS)})"
        )
    return text
