"""The campaign spec (TOML) and its expansion into rows.

::

    [campaign]
    name = "ledge_speed"      # the default output folder is out/campaigns/<name>
    experiment = "walk"       # "walk" (run_walk), "cliff" (run_cliff) or "stairs" (run_stairs)
    seconds = 6.0             # walk: simulated time per run, s (default: the route's, or 10)
    timeout_s = 600.0         # wall-clock limit of one run, s
    samples = 0               # draws of the sampled axes per grid point (>= 1 if any)
    sample_seed = 0           # seed of those draws and of subsample
    subsample = 0             # > 0: run only this many rows of the expansion, drawn with the seed

    [scene]                   # walk: the scene family (or a built-in scene), see templates.py
    template = "ledge"

    [config]                  # base controller configuration (a configuration file's tables)
    mpc = { horizon = 10 }

    [fixed]                   # parameters with one value (columns too), the keys of [axes]
    "command.gait" = "trot"

    [axes]                    # axis key -> values (axes.py); keys in inputs.py
    "scene.height" = [0.05, 0.10, 0.15]
    "command.vx" = { range = [0.2, 0.8], step = 0.2 }
    seed = { range = [0, 2] }

Rows are the product of the grid axes in the order written (the last one varies fastest), each
repeated ``samples`` times with the sampled axes drawn. A row's identity (``run_id``) is a
hash of its parameters and of everything campaign-wide that a run reads (the experiment, the
seconds, the template and route texts, the base configuration), so the same spec expands to the
same ids and a re-run can skip the finished ones.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional, Union

import numpy as np

from ..config import read_toml_file
from ..errors import ProprioSafeError
from ..jsonio import dumps
from .axes import Axis, AxisError, Value, flatten_axes, parse_axis
from .inputs import EXPERIMENTS, InputError, check_key, check_row
from .templates import TemplateError, placeholders, read_template

_TABLES = ("campaign", "scene", "config", "fixed", "axes")
_CAMPAIGN_KEYS = {
    "name": str,
    "experiment": str,
    "seconds": float,
    "route": str,
    "timeout_s": float,
    "samples": int,
    "sample_seed": int,
    "subsample": int,
    "description": str,
}


class SpecError(ProprioSafeError, ValueError):
    """A campaign spec that cannot be expanded; the message names the file and the key."""


@dataclass(frozen=True)
class RunRow:
    """One run: its position in the expansion, its ``run_id``, its ``params`` (the axis and
    fixed values: the spec columns of the table) and the campaign-wide ``context`` (plain
    JSON data: experiment, seconds, templates, routes, base configuration)."""

    index: int
    run_id: str
    params: dict[str, Value]
    context: dict[str, Any]


@dataclass(frozen=True)
class CampaignSpec:
    """A parsed spec: see the module docs for the fields."""

    name: str
    experiment: str
    timeout_s: float
    samples: int
    sample_seed: int
    subsample: int
    axes: tuple[Axis, ...]
    context: dict[str, Any]
    source: str

    @property
    def fingerprint(self) -> str:
        """Hash of what makes two specs write the same table: the context and the axis keys
        and kinds (axis values may grow: a re-run then only adds rows)."""
        payload = {"context": self.context, "columns": [(a.key, a.kind) for a in self.axes]}
        return _hash(payload)


def _hash(payload: Any) -> str:
    text = dumps(payload, indent=None)
    return hashlib.sha256(text.encode()).hexdigest()


def _typed(where: str, value: Any, want: type) -> Any:
    if want is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value
        ):
            raise SpecError(f"{where}: {value!r} (expected a number)")
        return float(value)
    if want is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise SpecError(f"{where}: {value!r} (expected an integer)")
    if want is str and not isinstance(value, str):
        raise SpecError(f"{where}: {value!r} (expected a string)")
    return value


def parse_spec(data: Mapping[str, Any], source: str = "<spec>",
               base_dir: Optional[Path] = None) -> CampaignSpec:
    """A :class:`CampaignSpec` from the tables of a spec file; paths (templates, routes) are
    relative to ``base_dir``. Raises :class:`SpecError` naming ``source`` and the key."""
    try:
        return _parse(data, source, base_dir)
    except (AxisError, InputError, TemplateError, ValueError) as e:
        if isinstance(e, SpecError):
            raise
        raise SpecError(f"{source}: {e}") from None


def _parse(data: Mapping[str, Any], source: str, base_dir: Optional[Path]) -> CampaignSpec:
    for key in data:
        if key not in _TABLES:
            raise SpecError(f"{source}: {key}: unknown table (expected {', '.join(_TABLES)})")
    camp = data.get("campaign", {})
    if not isinstance(camp, Mapping):
        raise SpecError(f"{source}: campaign: expected a table")
    c: dict[str, Any] = {}
    for key, value in camp.items():
        if key not in _CAMPAIGN_KEYS:
            raise SpecError(f"{source}: campaign.{key}: unknown key (expected one of "
                            f"{', '.join(sorted(_CAMPAIGN_KEYS))})")
        c[key] = _typed(f"{source}: campaign.{key}", value, _CAMPAIGN_KEYS[key])
    name = c.get("name", Path(source).stem)
    experiment = c.get("experiment", "walk")
    if experiment not in EXPERIMENTS:
        raise SpecError(f"{source}: campaign.experiment: {experiment!r} (expected one of "
                        f"{', '.join(EXPERIMENTS)})")
    timeout_s = c.get("timeout_s", 600.0)
    if timeout_s <= 0:
        raise SpecError(f"{source}: campaign.timeout_s: {timeout_s!r} (expected > 0)")
    for key in ("samples", "sample_seed", "subsample"):
        if c.get(key, 0) < 0:
            raise SpecError(f"{source}: campaign.{key}: {c[key]!r} (expected >= 0)")
    if experiment in ("cliff", "stairs"):
        for key in ("seconds", "route"):
            if key in c:
                raise SpecError(f"{source}: campaign.{key}: not used by a {experiment} campaign "
                                "(its route is the experiment's)")
        if "scene" in data:
            instead = ("the cliff.height_m axis" if experiment == "cliff"
                       else "the stairs.direction, stairs.rise_m and stairs.steps axes")
            raise SpecError(f"{source}: scene: not used by a {experiment} campaign "
                            f"(use {instead})")
    if "seconds" in c and c["seconds"] <= 0:
        raise SpecError(f"{source}: campaign.seconds: {c['seconds']!r} (expected > 0)")

    context: dict[str, Any] = {"experiment": experiment}
    if "seconds" in c:
        context["seconds"] = c["seconds"]
    config = data.get("config", {})
    if not isinstance(config, Mapping):
        raise SpecError(f"{source}: config: expected a table")
    context["config"] = json.loads(dumps(config, indent=None))

    # axes and fixed values
    axes_table = data.get("axes", {})
    fixed_table = data.get("fixed", {})
    for t, v in (("axes", axes_table), ("fixed", fixed_table)):
        if not isinstance(v, Mapping):
            raise SpecError(f"{source}: {t}: expected a table")
    axes: list[Axis] = []
    for key, value in flatten_axes(axes_table).items():
        axes.append(parse_axis(key, value))
    for key, value in flatten_axes(fixed_table).items():
        if any(a.key == key for a in axes):
            raise SpecError(f"{source}: fixed.{key}: also an axis")
        if isinstance(value, (list, Mapping)):
            raise SpecError(f"{source}: fixed.{key}: {value!r} (expected one value; "
                            "several values make an axis)")
        axes.append(parse_axis(key, [value]))
    for axis in axes:
        check_key(axis.key, axis.kind, experiment)
    sampled = [a.key for a in axes if a.sampled]
    samples = c.get("samples", 0)
    if sampled and samples < 1:
        raise SpecError(f"{source}: campaign.samples: {samples} (expected >= 1: axes."
                        f"{sampled[0]} is sampled)")
    if samples and not sampled:
        raise SpecError(f"{source}: campaign.samples: {samples} (no axis is sampled: use "
                        "uniform, randint or choice, or leave samples out)")

    # scene family and routes (walk): their texts travel in the context
    keys = {a.key: a for a in axes}
    if experiment == "walk":
        scene_t = data.get("scene", {})
        if not isinstance(scene_t, Mapping) or set(scene_t) - {"template"}:
            raise SpecError(f"{source}: scene: expected a table with the key template")
        if "template" in scene_t and "scene" in keys:
            raise SpecError(f"{source}: scene.template: cannot be combined with axes.scene "
                            "(the axis names the templates)")
        names = list(keys["scene"].values) if "scene" in keys else []
        if "template" in scene_t:
            context["scene"] = _typed(f"{source}: scene.template", scene_t["template"], str)
            names = [context["scene"]]
        templates = {}
        used: set[str] = set()
        for n in names:
            src, text = read_template(str(n), base_dir, "scene.template")
            templates[n] = {"source": Path(src).name, "text": text}
            used.update(placeholders(text))
        context["templates"] = templates
        for key in keys:
            if key.startswith("scene.") and key[len("scene."):] not in used:
                raise SpecError(f"{source}: axes.{key}: no scene template has a placeholder "
                                f"${{{key[len('scene.'):]}}}")
        routes = list(keys["route"].values) if "route" in keys else []
        if "route" in c:
            if "route" in keys:
                raise SpecError(f"{source}: campaign.route: also an axis")
            context["route"] = c["route"]
            routes = [c["route"]]
        context["routes"] = {}
        for r in routes:
            path = Path(str(r))
            path = path if path.is_absolute() or base_dir is None else base_dir / path
            context["routes"][r] = read_toml_file(path, "route", SpecError).get("segment", [])
    return CampaignSpec(
        name=name, experiment=experiment, timeout_s=timeout_s, samples=samples,
        sample_seed=c.get("sample_seed", 0), subsample=c.get("subsample", 0),
        axes=tuple(axes), context=context, source=source,
    )


def load_spec(path: Union[str, os.PathLike[str]]) -> CampaignSpec:
    """Reads and parses a spec file (relative paths in it are relative to the file)."""
    p = Path(path)
    data = read_toml_file(p, "campaign spec", SpecError)
    return parse_spec(data, source=os.fspath(path), base_dir=p.parent)


def expand(spec: CampaignSpec, *, validate: bool = True) -> list[RunRow]:
    """The run list of ``spec``: the product of the grid axes times ``samples`` draws (or a
    seeded subsample of it). With ``validate`` every distinct combination of scene, command and
    configuration parameters is built once, so a bad value fails here, naming its key, rather
    than in a worker."""
    grid = [a for a in spec.axes if not a.sampled]
    sampled = [a for a in spec.axes if a.sampled]
    rng = np.random.default_rng(spec.sample_seed)
    params_list: list[dict[str, Value]] = []
    for combo in itertools.product(*(a.values for a in grid)):
        base = dict(zip((a.key for a in grid), combo))
        for _ in range(max(1, spec.samples)):
            drawn = {a.key: a.draw(rng) for a in sampled}
            params_list.append({a.key: {**base, **drawn}[a.key] for a in spec.axes})
    if spec.subsample and spec.subsample < len(params_list):
        pick = np.sort(rng.choice(len(params_list), spec.subsample, replace=False))
        params_list = [params_list[i] for i in pick]
    ctx_hash = _hash(spec.context)
    rows = [RunRow(i, _hash([ctx_hash, p])[:20], p, spec.context)
            for i, p in enumerate(params_list)]
    if len({r.run_id for r in rows}) != len(rows):
        raise SpecError(f"{spec.source}: the expansion repeats a row (sampled axes drew the "
                        "same values twice): use wider ranges or fewer samples")
    if validate:
        _validate(spec, rows)
    return rows


def _validate(spec: CampaignSpec, rows: list[RunRow]) -> None:
    # one check per distinct combination of the parameters other than the seed
    seen: set[str] = set()
    for row in rows:
        key = dumps({k: v for k, v in row.params.items() if k != "seed"}, indent=None)
        if key in seen:
            continue
        seen.add(key)
        try:
            check_row(row.params, spec.context)
        except ValueError as e:
            raise SpecError(f"{spec.source}: row {row.index} {row.params}: {e}") from None
