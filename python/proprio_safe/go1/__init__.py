"""Go1 low-level protocol (unitree_legged_sdk 3.8, Go1): wire layouts, CRC, codec, UDP link,
the SDK's safety functions and command guards, and the wireless remote.

The controller-side currency is :class:`proprio_safe.lowlevel.LowState` (in) and
:class:`proprio_safe.lowlevel.MotorCommand` (out); this package turns them into the exact bytes
the robot and the SDK exchange.
"""

from .codec import (
    LOW_CMD,
    LOW_STATE,
    LowCmdDecoder,
    LowCmdEncoder,
    LowCmdPacket,
    LowStateDecoder,
    LowStateEncoder,
    LowStatePacket,
)
from .connection import Go1Connection, LinkCounters, RobotSideConnection
from .crc import crc32
from .remote import WirelessRemote, decode_wireless_remote
from .safety import GO1_LIMITS, Go1Safety, TorqueGuard, UnsafeCommandError, check_finite_command
from .wire import BadHeadError, BadLengthError, BadValueError, CrcError, ProtocolError

__all__ = [
    "GO1_LIMITS",
    "LOW_CMD",
    "LOW_STATE",
    "BadHeadError",
    "BadLengthError",
    "BadValueError",
    "CrcError",
    "Go1Connection",
    "Go1Safety",
    "LinkCounters",
    "LowCmdDecoder",
    "LowCmdEncoder",
    "LowCmdPacket",
    "LowStateDecoder",
    "LowStateEncoder",
    "LowStatePacket",
    "ProtocolError",
    "RobotSideConnection",
    "TorqueGuard",
    "UnsafeCommandError",
    "WirelessRemote",
    "check_finite_command",
    "crc32",
    "decode_wireless_remote",
]
