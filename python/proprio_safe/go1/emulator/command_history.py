"""A fixed-capacity ring of received motor commands (what the emulator was told to do)."""

from __future__ import annotations

import numpy as np

from ...lowlevel import NUM_MOTORS, MotorCommand

_FIELDS = ("tau", "q", "dq", "kp", "kd")


class CommandHistory:
    """The last ``capacity`` commands with their receive times, in preallocated arrays.

    Args:
        capacity: commands kept (older ones are overwritten).

    Attributes:
        total: commands recorded since construction (may exceed ``capacity``).
    """

    def __init__(self, capacity: int) -> None:
        if capacity < 1:
            raise ValueError(f"capacity: {capacity!r} (expected >= 1 commands)")
        self._capacity = int(capacity)
        self._time = np.zeros(capacity)
        self._mode = np.zeros((capacity, NUM_MOTORS), np.uint8)
        self._values = {name: np.zeros((capacity, NUM_MOTORS)) for name in _FIELDS}
        self.total = 0

    def __len__(self) -> int:
        return min(self.total, self._capacity)

    def append(self, time_s: float, cmd: MotorCommand) -> None:
        """Records ``cmd`` received at ``time_s`` (s)."""
        i = self.total % self._capacity
        self._time[i] = time_s
        self._mode[i] = cmd.mode
        for name in _FIELDS:
            self._values[name][i] = getattr(cmd, name)
        self.total += 1

    def arrays(self) -> dict[str, np.ndarray]:
        """Copies, oldest first: ``time`` (n,), ``mode`` (n, 12) and tau, q, dq, kp, kd (n, 12)."""
        n = len(self)
        order = np.arange(self.total - n, self.total) % self._capacity
        out: dict[str, np.ndarray] = {"time": self._time[order], "mode": self._mode[order]}
        out.update({name: self._values[name][order] for name in _FIELDS})
        return out
