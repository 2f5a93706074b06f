"""Scene families: a TOML scene (docs/scenes.md) with ``${param}`` placeholders, one scene per
set of parameter values (e.g. a ledge height or a slope angle).

A template is named by a file of ``campaign/templates`` (``"ledge"``), a path (relative to the
spec), or a built-in scene (no placeholders). Its text travels with every row, so a run never
reads the file again (a remote worker needs no copy of it).
"""

from __future__ import annotations

import json
import os
import re
import string
import sys
from pathlib import Path
from typing import Any, Mapping, Optional

from ..errors import ProprioSafeError
from ..sim.scene import SCENES_DIR, Scene, scene_from_dict

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python < 3.11 only
    import tomli as tomllib

#: The scene templates shipped with the package.
TEMPLATES_DIR = Path(__file__).with_name("templates")

_PLACEHOLDER = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)\}")


class TemplateError(ProprioSafeError, ValueError):
    """A template that cannot be found, read or filled; the message names the key."""


def template_names() -> list[str]:
    """The names of the shipped templates."""
    return sorted(p.stem for p in TEMPLATES_DIR.glob("*.toml"))


def read_template(name: str, base_dir: Optional[Path], where: str) -> tuple[str, str]:
    """(source label, text) of the template ``name``: a shipped template, a path (relative to
    ``base_dir``) or a built-in scene."""
    candidates = [TEMPLATES_DIR / f"{name}.toml", SCENES_DIR / f"{name}.toml"]
    if name.endswith(".toml") or os.sep in name or "/" in name:
        p = Path(name)
        candidates = [p if p.is_absolute() or base_dir is None else base_dir / p]
    for path in candidates:
        if path.is_file():
            return str(path), path.read_text()
    raise TemplateError(
        f"{where}: {name!r}: no such template (expected a TOML path or one of "
        f"{', '.join(template_names())}, or a built-in scene name)"
    )


def placeholders(text: str) -> list[str]:
    """The parameter names of ``${name}`` placeholders in ``text``, sorted."""
    return sorted(set(_PLACEHOLDER.findall(text)))


def _literal(value: Any) -> str:
    """``value`` as a TOML literal."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    return repr(value)


def fill(text: str, params: Mapping[str, Any], source: str) -> Scene:
    """The scene of ``text`` with each ``${name}`` replaced by ``params[name]`` (parameters
    without a placeholder are ignored: a spec may mix templates); the scene's name gets the
    values used appended (``ledge[height=0.1]``)."""
    params = {k: v for k, v in params.items() if k in placeholders(text)}
    missing = [p for p in placeholders(text) if p not in params]
    if missing:
        raise TemplateError(f"{source}: no value for placeholder ${{{missing[0]}}} "
                            f"(give an axis scene.{missing[0]})")
    filled = string.Template(text).substitute({k: _literal(v) for k, v in params.items()})
    try:
        d = tomllib.loads(filled)
    except tomllib.TOMLDecodeError as e:
        raise TemplateError(f"{source}: not valid TOML once filled ({e})") from None
    if params:
        values = ",".join(f"{k}={params[k]}" for k in sorted(params))
        d["name"] = f"{d.get('name', 'scene')}[{values}]"
    return scene_from_dict(d, f"{source} with {dict(sorted(params.items()))}")
