"""The Go1 wireless remote as it arrives in ``LowState.wirelessRemote`` (40 bytes, joystick.h).

Layout: head (2 bytes), buttons (uint16 bitfield), five float32 axes lx, rx, ry, L2, ly, and 16
idle bytes. Button bits 0..15 are :data:`BUTTON_NAMES` in order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .wire import WIRELESS_REMOTE_DTYPE, WIRELESS_REMOTE_LENGTH, BadLengthError, BadValueError

#: Button names by bit (joystick.h): bit 0 is R1, bit 15 is left.
BUTTON_NAMES = (
    "R1",
    "L1",
    "start",
    "select",
    "R2",
    "L2",
    "F1",
    "F2",
    "A",
    "B",
    "X",
    "Y",
    "up",
    "right",
    "down",
    "left",
)
_AXES = ("lx", "rx", "ry", "l2", "ly")
_WIRE_AXES = ("lx", "rx", "ry", "L2", "ly")


@dataclass(frozen=True)
class WirelessRemote:
    """A decoded wireless remote reading.

    Attributes:
        buttons: the raw 16-bit button field (bit i is :data:`BUTTON_NAMES` [i]).
        lx, ly: left stick, x and y axes (unitless; the SDK examples treat them as -1..1).
        rx, ry: right stick, x and y axes.
        l2: analog L2 trigger (the L2 *button* is the bit named "L2").
        head: the 2 head bytes.
        idle: the 16 trailing bytes.
    """

    buttons: int = 0
    lx: float = 0.0
    rx: float = 0.0
    ry: float = 0.0
    l2: float = 0.0
    ly: float = 0.0
    head: bytes = bytes(2)
    idle: bytes = bytes(16)

    def pressed(self, name: str) -> bool:
        """Whether the button ``name`` (one of :data:`BUTTON_NAMES`) is pressed."""
        try:
            bit = BUTTON_NAMES.index(name)
        except ValueError:
            raise ValueError(f"button {name!r} is not one of {BUTTON_NAMES}") from None
        return bool(self.buttons >> bit & 1)

    @property
    def pressed_buttons(self) -> tuple[str, ...]:
        """Names of the pressed buttons, in bit order."""
        return tuple(n for i, n in enumerate(BUTTON_NAMES) if self.buttons >> i & 1)

    @classmethod
    def with_buttons(cls, *names: str, **axes: float) -> WirelessRemote:
        """A reading with the named buttons pressed and the given axes (for tests/emulation)."""
        bits = 0
        for name in names:
            if name not in BUTTON_NAMES:
                raise ValueError(f"button {name!r} is not one of {BUTTON_NAMES}")
            bits |= 1 << BUTTON_NAMES.index(name)
        fields: dict[str, Any] = dict(axes)  # the float axes by name
        return cls(buttons=bits, **fields)

    def encode(self) -> bytes:
        """The 40 wire bytes. Raises BadValueError for an out-of-range field."""
        if not 0 <= int(self.buttons) < 2**16:
            raise BadValueError(f"WirelessRemote.buttons: {self.buttons!r} is not a uint16")
        if len(self.head) != 2 or len(self.idle) != 16:
            raise BadValueError(
                f"WirelessRemote: head/idle are {len(self.head)}/{len(self.idle)} bytes, "
                "expected 2/16"
            )
        rec = np.zeros((), WIRELESS_REMOTE_DTYPE)
        rec["head"] = np.frombuffer(self.head, np.uint8)
        rec["btn"] = int(self.buttons)
        for attr, wire in zip(_AXES, _WIRE_AXES):
            value = float(getattr(self, attr))
            if not (math.isfinite(value) and abs(value) <= float(np.finfo(np.float32).max)):
                raise BadValueError(f"WirelessRemote.{attr}: {value!r} is not a finite float32")
            rec[wire] = value
        rec["idle"] = np.frombuffer(self.idle, np.uint8)
        return rec.tobytes()


def decode_wireless_remote(data: bytes | bytearray | memoryview) -> WirelessRemote:
    """Decodes the 40 remote bytes. Raises BadLengthError for another length and BadValueError
    for a non-finite axis."""
    if len(data) != WIRELESS_REMOTE_LENGTH:
        raise BadLengthError(f"wirelessRemote: got {len(data)} bytes, expected 40")
    rec = np.frombuffer(bytes(data), WIRELESS_REMOTE_DTYPE)[0]
    axes = {attr: float(rec[wire]) for attr, wire in zip(_AXES, _WIRE_AXES)}
    for attr, value in axes.items():
        if not math.isfinite(value):
            raise BadValueError(f"wirelessRemote.{attr}: value {value!r} is not finite")
    return WirelessRemote(
        buttons=int(rec["btn"]),
        head=rec["head"].tobytes(),
        idle=rec["idle"].tobytes(),
        **axes,
    )
