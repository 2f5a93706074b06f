"""Timed command routes: a run can first collect terrain, then head for a hazard.

A route file is TOML with an array of segments, each lasting ``duration`` seconds::

    [[segment]]
    duration = 4.0
    vx = 0.3
    [[segment]]
    duration = 3.0
    yaw_rate = 0.5
    gait = "trot"

Keys of a segment: ``duration`` (s, > 0) and any field of
:class:`~proprio_safe.controller.Command` (``vx``, ``vy`` in m/s, ``yaw_rate`` in rad/s,
``body_height`` in m, ``gait``, ``pitch``/``roll`` offsets in rad). After the last segment the
last command holds.
"""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from .config import read_toml_file
from .controller import Command
from .errors import ProprioSafeError


class RouteError(ProprioSafeError, ValueError):
    """A route file or segment was malformed; the message names the file and the key."""


@dataclass(frozen=True)
class Segment:
    """One route segment: ``command`` held for ``duration`` seconds."""

    duration: float
    command: Command


@dataclass(frozen=True)
class Route:
    """A timed list of commands."""

    segments: tuple[Segment, ...]

    @classmethod
    def constant(cls, command: Command, seconds: float) -> Route:
        """A route holding one command for ``seconds``."""
        return cls((Segment(float(seconds), command),))

    @property
    def duration(self) -> float:
        """Total duration of the segments, s."""
        return sum(s.duration for s in self.segments)

    def command_at(self, t: float) -> Command:
        """The command active at time ``t`` (s); the last one holds after the end."""
        acc = 0.0
        for seg in self.segments:
            acc += seg.duration
            if t < acc:
                return seg.command
        return self.segments[-1].command


def route_from_segments(items: Sequence[Mapping[str, Any]], source: str = "<route>") -> Route:
    """Builds a :class:`Route` from a list of segment mappings (see the module docs)."""
    if not items:
        raise RouteError(f"{source}: segment: expected at least one [[segment]]")
    names = {f.name for f in dataclasses.fields(Command)}
    segments = []
    for i, item in enumerate(items):
        where = f"{source}: segment[{i}]"
        if not isinstance(item, Mapping):
            raise RouteError(f"{where}: expected a table")
        d = dict(item)
        duration = d.pop("duration", None)
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) or duration <= 0:
            raise RouteError(f"{where}.duration: expected a number > 0, got {duration!r}")
        unknown = set(d) - names
        if unknown:
            raise RouteError(
                f"{where}.{sorted(unknown)[0]}: unknown key (expected duration or one of "
                f"{', '.join(sorted(names))})"
            )
        try:
            cmd = Command(**d).validate()
        except (TypeError, ValueError) as e:
            raise RouteError(f"{where}: {e}") from None
        segments.append(Segment(float(duration), cmd))
    return Route(tuple(segments))


def load_route(path: str | os.PathLike[str]) -> Route:
    """Reads a route TOML file."""
    data = read_toml_file(path, "route", RouteError)
    return route_from_segments(data.get("segment", []), source=os.fspath(path))
