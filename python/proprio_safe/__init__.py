"""proprio_safe: terrain-aware safe locomotion for the Unitree Go1 using proprioception alone.

The Rust core (:mod:`proprio_safe._core`) holds estimation and the CBF-MPC; this package wraps it
with configuration, a MuJoCo simulator adapter, a Go1 low-level UDP driver and experiments.
"""

from ._core import __version__

__all__ = ["__version__"]
