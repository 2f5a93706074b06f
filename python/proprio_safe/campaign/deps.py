"""The optional dependencies of campaigns (the ``campaign`` extra) and a clear error when one
is missing."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import ProprioSafeError

#: The install command named by the error.
INSTALL_HINT = "pip install 'proprio_safe[campaign]'"


class MissingExtraError(ProprioSafeError, ValueError):
    """A package of the ``campaign`` extra is not installed."""


def require(module: str, purpose: str) -> ModuleType:
    """Imports ``module`` or raises :class:`MissingExtraError` naming it, what needs it and the
    extra that installs it."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtraError(
            f"{purpose} needs the Python package {module!r}, which is not installed; it comes "
            f"with the 'campaign' extra: {INSTALL_HINT}"
        ) from None
