"""Reading scene TOML files and writing normalised scene dicts back as TOML."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any

from .errors import SceneError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised only on Python < 3.11
    import tomli as tomllib


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file; SceneError names the file for missing files and syntax errors."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise SceneError(f"{path}: cannot read scene file ({err.strerror})") from err
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: malformed TOML: {err}") from err


def _value(v: Any, where: str) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise SceneError(f"{where}: expected a finite number, got {v!r}")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are valid TOML basic-string escapes
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x, where) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_value(x, f'{where}.{k}')}" for k, x in v.items()) + "}"
    raise SceneError(f"{where}: cannot write a {type(v).__name__} as TOML")


def dump_toml(d: dict[str, Any]) -> str:
    """TOML text for a scene dict: scalars and inline tables first, then ``[[feature]]`` tables."""
    lines = [f"{k} = {_value(v, k)}" for k, v in d.items() if k != "feature"]
    for i, feature in enumerate(d.get("feature", [])):
        lines += ["", "[[feature]]"]
        lines += [f"{k} = {_value(v, f'feature[{i}].{k}')}" for k, v in feature.items()]
    return "\n".join(lines) + "\n"
