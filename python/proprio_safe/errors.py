"""The package's exception hierarchy.

Every error proprio_safe raises on purpose derives from :class:`ProprioSafeError`. The Rust core
raises the three classes below by the kind of its error (``_core`` creates them; they are the same
class objects here):

- :class:`ConfigError` (also a ``ValueError``): a configuration key unknown, of the wrong kind,
  out of range or inconsistent; the message names the key, the value and what was expected.
- :class:`InputError` (also a ``ValueError``): a per-tick input (sensor reading, command, base
  state) missing, mis-shaped or not finite; the message names the field (and the index).
- :class:`SolverError`: the QP solver failed.

Python-side error classes of the package (link, safety, route, ...) derive from
:class:`ProprioSafeError` too, and from ``ValueError`` where callers catch that.
"""

from __future__ import annotations

from ._core import ConfigError, InputError, ProprioSafeError, SolverError

__all__ = ["ConfigError", "InputError", "ProprioSafeError", "SolverError"]
