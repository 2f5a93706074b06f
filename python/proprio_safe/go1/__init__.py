"""Go1 low-level driver (unitree_legged_sdk 3.8, Go1), in layers that import one way:

- :mod:`.protocol`: wire layouts, CRC, field values, codec, packets, the wireless remote's bytes;
- :mod:`.link`: the UDP connection (either end) and the fixed-rate loop clock;
- :mod:`.safety`: the SDK's safety functions, command guards and the communication watchdog;
- :mod:`.logs`: the binary log, its records, a run's result and the offline replay;
- :mod:`.runner`: the onboard 500 Hz loop, its configuration, stand-up, real-time setup, teleop;
- :mod:`.emulator`: a MuJoCo Go1 on the robot side of the link (imports MuJoCo; nothing else
  here does, so ``import proprio_safe.go1`` loads neither MuJoCo nor matplotlib).

The controller-side currency is :class:`proprio_safe.lowlevel.LowState` (in) and
:class:`proprio_safe.lowlevel.MotorCommand` (out); the protocol turns them into the exact bytes
the robot and the SDK exchange. The public names of every layer are re-exported here;
``Go1Emulator`` is loaded on first access.
"""

from typing import Any

from .link.connection import Go1Connection, LinkCounters, RobotSideConnection
from .link.rate import FixedRateClock, LoopTiming, TimingSummary
from .logs.log import LogFormatError, LogWriter, read_log
from .logs.replay import ReplayError, replay_log, write_replay
from .logs.run_result import RunResult
from .protocol.batch import LOW_CMD, LOW_STATE
from .protocol.codec import LowCmdDecoder, LowCmdEncoder, LowStateDecoder, LowStateEncoder
from .protocol.crc import crc32
from .protocol.packets import LowCmdPacket, LowStatePacket
from .protocol.remote import WirelessRemote, decode_wireless_remote
from .protocol.wire import BadHeadError, BadLengthError, BadValueError, CrcError, ProtocolError
from .runner.config import RunnerConfig, TeleopConfig, load_runner_config
from .runner.onboard import OnboardRunner, RunnerState
from .runner.realtime import RealtimeSettings, RealtimeSetupError
from .runner.standup import STAND_Q, StandUp
from .runner.teleop import RemoteTeleop
from .safety.guard import CommandSafety
from .safety.sdk import GO1_LIMITS, Go1Safety, TorqueGuard, UnsafeCommandError, check_finite_command

__all__ = [
    "GO1_LIMITS",
    "LOW_CMD",
    "LOW_STATE",
    "STAND_Q",
    "BadHeadError",
    "BadLengthError",
    "BadValueError",
    "CommandSafety",
    "CrcError",
    "FixedRateClock",
    "Go1Connection",
    "Go1Emulator",
    "Go1Safety",
    "LinkCounters",
    "LogFormatError",
    "LogWriter",
    "LoopTiming",
    "LowCmdDecoder",
    "LowCmdEncoder",
    "LowCmdPacket",
    "LowStateDecoder",
    "LowStateEncoder",
    "LowStatePacket",
    "OnboardRunner",
    "ProtocolError",
    "RealtimeSettings",
    "RealtimeSetupError",
    "RemoteTeleop",
    "ReplayError",
    "RobotSideConnection",
    "RunResult",
    "RunnerConfig",
    "RunnerState",
    "StandUp",
    "TeleopConfig",
    "TimingSummary",
    "TorqueGuard",
    "UnsafeCommandError",
    "WirelessRemote",
    "check_finite_command",
    "crc32",
    "decode_wireless_remote",
    "load_runner_config",
    "read_log",
    "replay_log",
    "write_replay",
]


def __getattr__(name: str) -> Any:
    """``Go1Emulator`` on first access, so that importing the driver does not import MuJoCo."""
    if name == "Go1Emulator":
        from .emulator.server import Go1Emulator

        return Go1Emulator
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
