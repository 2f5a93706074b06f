"""proprio_safe: terrain-aware safe locomotion for the Unitree Go1 using proprioception alone.

The Rust core (:mod:`proprio_safe._core`) holds estimation and the CBF-MPC; this package wraps it
with configuration, a MuJoCo simulator adapter (:mod:`proprio_safe.sim`), a Go1 low-level UDP
driver (:mod:`proprio_safe.go1`) and the paper's experiments (:mod:`proprio_safe.experiments`).
Importing the package itself loads neither MuJoCo nor the network code.
"""

from ._core import __version__
from .config import ControllerConfig, load_config
from .controller import BaseState, Command, Controller
from .lowlevel import LowState, MotorCommand

__all__ = [
    "BaseState",
    "Command",
    "Controller",
    "ControllerConfig",
    "LowState",
    "MotorCommand",
    "__version__",
    "load_config",
]
