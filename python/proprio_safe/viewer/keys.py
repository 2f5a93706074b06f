"""Keyboard teleop of the viewer: GLFW key codes to actions, and the teleop state they change.

The passive viewer hands every key press to a callback with its GLFW code. The keys below were
chosen among those that reach the callback without a visible side effect in MuJoCo's viewer
(arrows, page up/down, return, space, backspace); the gait keys 1-5 also toggle the viewer's geom
groups 1-5, which :func:`undo_viewer_toggle` reverts, and ``B`` also flips the viewer's
perturbation-force flag (drawn only while dragging a body with the mouse).

:func:`apply_key` is pure: (state, key) -> new state, so keys and scripts are testable without a
window.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Sequence, Union

from ..controller import Command

# GLFW key codes (glfw3.h).
KEY_SPACE = 32
KEY_1 = 49
KEY_B = 66
KEY_ENTER = 257
KEY_BACKSPACE = 259
KEY_RIGHT = 262
KEY_LEFT = 263
KEY_DOWN = 264
KEY_UP = 265
KEY_PAGE_UP = 266
KEY_PAGE_DOWN = 267

#: Velocity step of one arrow press, m/s, and of one page up/down press, rad/s.
VELOCITY_STEP = 0.1
YAW_STEP = 0.2
#: Command limits of the teleop (inside :meth:`Command.validate`'s), m/s, m/s, rad/s.
VX_MAX = 1.0
VY_MAX = 0.5
YAW_MAX = 1.5

#: Gait of each number key, 1..5.
GAIT_KEYS = ("stand", "trot", "walk", "pace", "bound")

#: Names a script may use for the keys (case-insensitive), as GLFW codes.
KEY_NAMES = {
    "up": KEY_UP,
    "down": KEY_DOWN,
    "left": KEY_LEFT,
    "right": KEY_RIGHT,
    "pageup": KEY_PAGE_UP,
    "pagedown": KEY_PAGE_DOWN,
    "enter": KEY_ENTER,
    "space": KEY_SPACE,
    "backspace": KEY_BACKSPACE,
    "b": KEY_B,
    **{str(i + 1): KEY_1 + i for i in range(len(GAIT_KEYS))},
}

#: The key help shown in ``--help`` and on screen.
KEY_HELP = (
    ("Up / Down", f"forward velocity +/- {VELOCITY_STEP:g} m/s"),
    ("Left / Right", f"lateral velocity +/- {VELOCITY_STEP:g} m/s (left +)"),
    ("PgUp / PgDn", f"yaw rate +/- {YAW_STEP:g} rad/s (left +)"),
    ("1 2 3 4 5", "gait: " + " ".join(GAIT_KEYS)),
    ("Enter", "stand: zero velocity, stand gait"),
    ("Space", "pause / resume"),
    ("B", "toggle the CBFs (rebuilds the controller)"),
    ("Backspace", "reset the robot and the controller"),
)


@dataclass(frozen=True)
class Teleop:
    """What the keys set: the command, pause, CBFs on/off, and requests the app loop serves.

    Attributes:
        command: the user command sent every tick.
        paused: the simulation is frozen (the window keeps drawing).
        cbf: the global and local CBF rows are on.
        reset_requested: Backspace was pressed; the loop resets and clears it.
        cbf_changed: B was pressed; the loop rebuilds the controller and clears it.
    """

    command: Command = Command(gait="stand")
    paused: bool = False
    cbf: bool = True
    reset_requested: bool = False
    cbf_changed: bool = False


def _clamp(value: float, limit: float) -> float:
    # Rounded so that repeated steps land on exact multiples (0.1 + 0.2 is not 0.3).
    return round(max(-limit, min(limit, value)), 6)


def _velocity(t: Teleop, **deltas: float) -> Teleop:
    c = t.command
    changes: dict[str, Any] = {}
    for name, delta in deltas.items():
        limit = {"vx": VX_MAX, "vy": VY_MAX, "yaw_rate": YAW_MAX}[name]
        changes[name] = _clamp(getattr(c, name) + delta, limit)
    new = dataclasses.replace(c, **changes)
    if new.gait == "stand" and any(v != 0.0 for v in (new.vx, new.vy, new.yaw_rate)):
        new = dataclasses.replace(new, gait="trot")  # a velocity needs stepping
    return dataclasses.replace(t, command=new)


def apply_key(t: Teleop, key: int) -> Teleop:
    """The teleop state after key ``key`` (GLFW code) is pressed; unknown keys change nothing.

    A velocity key while standing switches to trot (standing still cannot follow a velocity);
    Enter and the ``stand`` gait key zero the velocity."""
    if key == KEY_UP:
        return _velocity(t, vx=VELOCITY_STEP)
    if key == KEY_DOWN:
        return _velocity(t, vx=-VELOCITY_STEP)
    if key == KEY_LEFT:
        return _velocity(t, vy=VELOCITY_STEP)
    if key == KEY_RIGHT:
        return _velocity(t, vy=-VELOCITY_STEP)
    if key == KEY_PAGE_UP:
        return _velocity(t, yaw_rate=YAW_STEP)
    if key == KEY_PAGE_DOWN:
        return _velocity(t, yaw_rate=-YAW_STEP)
    if KEY_1 <= key < KEY_1 + len(GAIT_KEYS):
        gait = GAIT_KEYS[key - KEY_1]
        if gait == "stand":
            return dataclasses.replace(t, command=dataclasses.replace(
                t.command, vx=0.0, vy=0.0, yaw_rate=0.0, gait="stand"))
        return dataclasses.replace(t, command=dataclasses.replace(t.command, gait=gait))
    if key == KEY_ENTER:
        return dataclasses.replace(t, command=dataclasses.replace(
            t.command, vx=0.0, vy=0.0, yaw_rate=0.0, gait="stand"))
    if key == KEY_SPACE:
        return dataclasses.replace(t, paused=not t.paused)
    if key == KEY_B:
        return dataclasses.replace(t, cbf=not t.cbf, cbf_changed=True)
    if key == KEY_BACKSPACE:
        return dataclasses.replace(t, reset_requested=True)
    return t


def undo_viewer_toggle(key: int, geomgroup: Sequence[int]) -> Optional[list[int]]:
    """The viewer's geom groups with the toggle a gait key (1-5) made in them reverted, or None
    for the other keys. MuJoCo's viewer flips geom group N on key N before calling back."""
    if KEY_1 <= key < KEY_1 + len(GAIT_KEYS):
        groups = [int(g) for g in geomgroup]
        i = key - KEY_1 + 1
        if i < len(groups):
            groups[i] = 0 if groups[i] else 1
        return groups
    return None


@dataclass(frozen=True)
class ScriptedKey:
    """One key press of a script: at simulated time ``t`` (s), key ``key`` (GLFW code)."""

    t: float
    key: int
    name: str


def parse_script(text: str, source: str = "script") -> list[ScriptedKey]:
    """Timed key presses, one per line: ``SECONDS KEY`` (e.g. ``1.5 up``); ``#`` starts a comment.
    Key names: those of :data:`KEY_NAMES`. Returns them sorted by time.

    Raises:
        ValueError: a malformed line, naming the source, line and what was expected.
    """
    out: list[ScriptedKey] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        where = f"{source}:{n}"
        if len(parts) != 2:
            raise ValueError(f"{where}: {raw.strip()!r} is not 'SECONDS KEY'")
        try:
            t = float(parts[0])
        except ValueError:
            t = math.nan
        if not (math.isfinite(t) and t >= 0.0):
            raise ValueError(f"{where}: {parts[0]!r} is not a time >= 0 in s")
        name = parts[1].lower()
        if name not in KEY_NAMES:
            raise ValueError(
                f"{where}: key {parts[1]!r} is not one of {', '.join(sorted(KEY_NAMES))}"
            )
        out.append(ScriptedKey(t, KEY_NAMES[name], name))
    return sorted(out, key=lambda k: k.t)


def load_script(path: Union[str, Path]) -> list[ScriptedKey]:
    """:func:`parse_script` of a file."""
    p = Path(path)
    return parse_script(p.read_text(), source=str(p))
