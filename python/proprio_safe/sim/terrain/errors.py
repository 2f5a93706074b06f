"""The error raised for any bad scene description."""

from __future__ import annotations

from ...errors import ProprioSafeError


class SceneError(ProprioSafeError, ValueError):
    """A scene file or dict is malformed or out of range.

    The message names the source (file path, ``builtin:NAME`` or ``<dict>``), the offending key
    (e.g. ``feature[2].angle_deg``) and what was expected.
    """
