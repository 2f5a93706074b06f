"""The wireless remote as a user interface: sticks to a walking command, buttons to events.

Buttons (edges are detected between consecutive valid readings):

* ``A`` pressed: stand/walk toggle;
* ``B`` held: stop (damping, the run ends);
* ``start`` pressed: re-arm after a communication-watchdog stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...controller import Command
from ..protocol.remote import BUTTON_NAMES, decode_wireless_remote
from ..protocol.wire import ProtocolError
from .config import TeleopConfig


@dataclass(frozen=True)
class RemoteEvents:
    """What one remote reading asks for.

    Attributes:
        toggle: ``A`` went down since the previous reading.
        stop: ``B`` is held.
        rearm: ``start`` went down since the previous reading.
        vx, vy, yaw_rate: the stick command, m/s and rad/s (heading frame, y left, z up).
    """

    toggle: bool = False
    stop: bool = False
    rearm: bool = False
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0


_NEUTRAL = RemoteEvents()
_A, _B, _START = (1 << BUTTON_NAMES.index(name) for name in ("A", "B", "start"))


class RemoteTeleop:
    """Decodes the 40 remote bytes of each LowState into :class:`RemoteEvents`.

    Attributes:
        errors: readings rejected (undecodable, non-finite or out-of-range stick values); a
            rejected reading counts as neutral (no buttons, sticks centred).
        last_error: the message of the last rejection, or None.
    """

    def __init__(self, config: TeleopConfig | None = None) -> None:
        self.config = (config or TeleopConfig()).validate()
        self._previous = 0
        self.errors = 0
        self.last_error: str | None = None

    def _axis(self, name: str, value: float) -> float:
        if not (math.isfinite(value) and abs(value) <= 1.0):
            raise ValueError(f"wirelessRemote.{name}: {value!r} is outside [-1, 1]")
        return 0.0 if abs(value) < self.config.deadband else value

    def update(self, raw: bytes) -> RemoteEvents:
        """The events of one reading (``LowState.wireless_remote``)."""
        try:
            remote = decode_wireless_remote(raw)
            lx, ly, rx = (self._axis(n, getattr(remote, n)) for n in ("lx", "ly", "rx"))
        except (ProtocolError, ValueError) as exc:
            self.errors += 1
            self.last_error = str(exc)
            self._previous = 0
            return _NEUTRAL
        down = remote.buttons & ~self._previous
        self._previous = remote.buttons
        c = self.config
        return RemoteEvents(
            toggle=bool(down & _A),
            stop=bool(remote.buttons & _B),
            rearm=bool(down & _START),
            vx=c.max_vx * ly,
            vy=-c.max_vy * lx,
            yaw_rate=-c.max_yaw_rate * rx,
        )

    def command(self, events: RemoteEvents) -> Command:
        """The walking command of ``events`` (gait and body height from the config)."""
        c = self.config
        return Command(
            vx=events.vx, vy=events.vy, yaw_rate=events.yaw_rate,
            body_height=c.body_height, gait=c.gait,
        )
