"""From a row's parameters to the inputs of one experiment run: scene, controller
configuration, command route and experiment options.

The spec validates every row through these functions before anything runs (errors name the
axis key), and the run itself calls them again in its worker, so what was checked is what runs.

Parameter keys (axis names, the spec columns):

* ``seed``: the simulator's sensor-noise seed (integer);
* ``config.<table>.<field>``: an override of the controller configuration, applied over the
  spec's ``[config]`` table and checked by :func:`proprio_safe.config.config_from_dict`
  (``config.safety.theta_thr_deg`` in degrees works as in a configuration file);
* walk only: ``scene`` (a template or built-in scene name), ``scene.<param>`` (a template
  placeholder), ``command.<vx|vy|yaw_rate|gait|body_height|pitch|roll>`` (the constant command,
  Command's units) or ``route`` (a route TOML, relative to the spec);
* walk only: ``sensors`` (a sensor preset name, :data:`proprio_safe.sim.SENSOR_PRESETS`:
  ``ideal`` or ``realistic``) and ``sensors.<field>`` (a field of
  :class:`~proprio_safe.sim.faults.SensorFaults`, applied over the preset, the default
  ``ideal``);
* cliff only: ``cliff.<cbf|heading_deg|speed|height_m|approach_s|left_s>`` (the arguments of
  :func:`proprio_safe.experiments.safety.run_cliff`; ``height_m`` selects
  :func:`~proprio_safe.experiments.safety.cliff_scene`);
* stairs only: ``stairs.<direction|rise_m|steps|speed|cbf>`` (the arguments of
  :func:`proprio_safe.experiments.stairs.run_stairs`: ``"up"`` or ``"down"``, rise in m, number
  of steps, speed in m/s, both CBFs on or off; defaults up, 0.10 m, 8 steps, 0.3 m/s, CBFs on as
  in the stairs acceptance of docs/stairs.md).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from ..config import ConfigError, ControllerConfig, config_from_dict
from ..controller import Command
from ..errors import ProprioSafeError
from ..route import Route, route_from_segments
from ..sim.faults import SensorFaults
from ..sim.scene import Scene, load_scene
from ..sim.sensors import SENSOR_PRESETS, SensorConfig, sensor_preset
from .templates import fill

EXPERIMENTS = ("walk", "cliff", "stairs")

COMMAND_FIELDS = tuple(f.name for f in dataclasses.fields(Command))
#: The cliff options and the column kinds they accept.
CLIFF_FIELDS = {
    "cbf": ("bool",),
    "heading_deg": ("int", "float"),
    "speed": ("int", "float"),
    "height_m": ("int", "float"),
    "approach_s": ("int", "float"),
    "left_s": ("int", "float"),
}
#: The stairs options and the column kinds they accept.
STAIRS_FIELDS = {
    "direction": ("str",),
    "rise_m": ("int", "float"),
    "steps": ("int",),
    "speed": ("int", "float"),
    "cbf": ("bool",),
}
#: The fault fields a ``sensors.<field>`` axis may set, and the column kinds they accept.
SENSOR_FIELDS = {
    f.name: ("int",) if f.type in (int, "int") else ("int", "float")
    for f in dataclasses.fields(SensorFaults)
}


class InputError(ProprioSafeError, ValueError):
    """Parameters that do not make a run; the message names the key."""


def check_key(key: str, kind: str, experiment: str) -> None:
    """Raises :class:`InputError` naming ``axes.<key>`` if ``key`` is not a parameter of
    ``experiment`` or its values are of the wrong ``kind``."""
    where = f"axes.{key}"
    head, _, rest = key.partition(".")
    if key == "seed":
        if kind != "int":
            raise InputError(f"{where}: expected integers, got {kind} values")
        return
    if head == "config" and rest:
        return  # checked by config_from_dict per row
    if experiment == "walk":
        if key in ("scene", "route", "sensors"):
            if kind != "str":
                raise InputError(f"{where}: expected strings, got {kind} values")
            return
        if head == "scene" and rest and "." not in rest:
            return
        if head == "sensors" and rest in SENSOR_FIELDS:
            if kind not in SENSOR_FIELDS[rest]:
                raise InputError(
                    f"{where}: expected {' or '.join(SENSOR_FIELDS[rest])} values, got {kind}"
                )
            return
        if head == "command" and rest in COMMAND_FIELDS:
            want = ("str",) if rest == "gait" else ("int", "float")
            if kind not in want:
                raise InputError(f"{where}: expected {' or '.join(want)} values, got {kind}")
            return
        expected = ("seed, config.<table>.<field>, scene, scene.<param>, route, "
                    f"command.<{'|'.join(COMMAND_FIELDS)}>, sensors, "
                    f"sensors.<{'|'.join(SENSOR_FIELDS)}>")
    else:
        fields = CLIFF_FIELDS if experiment == "cliff" else STAIRS_FIELDS
        if head == experiment and rest in fields:
            if kind not in fields[rest]:
                raise InputError(
                    f"{where}: expected {' or '.join(fields[rest])} values, got {kind}"
                )
            return
        expected = f"seed, config.<table>.<field>, {experiment}.<{'|'.join(fields)}>"
    raise InputError(f"{where}: not a parameter of a {experiment} campaign (expected {expected})")


def _sub(params: Mapping[str, Any], head: str) -> dict[str, Any]:
    n = len(head) + 1
    return {k[n:]: v for k, v in params.items() if k.startswith(head + ".")}


def _deep_set(d: dict[str, Any], dotted: str, value: Any) -> None:
    *tables, last = dotted.split(".")
    for t in tables:
        d = d.setdefault(t, {})
        if not isinstance(d, dict):
            raise InputError(f"axes.config.{dotted}: config.{t} is not a table")
    d[last] = value


def config_of(params: Mapping[str, Any], context: Mapping[str, Any]) -> ControllerConfig:
    """The controller configuration: the spec's ``[config]`` with the row's ``config.*``; for
    a stairs campaign over the stairs' swing clearance
    (:data:`proprio_safe.experiments.stairs.STAIRS_CLEARANCE_M`, as ``run_stairs`` uses it)
    unless the spec sets ``swing.clearance``."""
    data = _copy(context.get("config", {}))
    if context.get("experiment") == "stairs":
        from ..experiments.stairs import STAIRS_CLEARANCE_M

        swing = data.setdefault("swing", {})
        if isinstance(swing, dict):
            swing.setdefault("clearance", STAIRS_CLEARANCE_M)
    for key, value in _sub(params, "config").items():
        _deep_set(data, key, value)
    try:
        return config_from_dict(data, source="[config] with the config.* axes")
    except ConfigError as e:
        raise InputError(str(e)) from None


def _copy(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _copy(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_copy(x) for x in v]
    return v


def scene_of(params: Mapping[str, Any], context: Mapping[str, Any]) -> Scene:
    """The scene of a walk row: the template named by ``scene`` (or the spec's
    ``[scene] template``) filled with the ``scene.*`` values."""
    name = params.get("scene", context.get("scene"))
    templates = context.get("templates", {})
    if name in templates:
        t = templates[name]
        return fill(t["text"], _sub(params, "scene"), t["source"])
    return load_scene(name or "flat")


def route_of(params: Mapping[str, Any], context: Mapping[str, Any]) -> tuple[Route, float]:
    """The route of a walk row and its simulated time, s: the ``route`` file's segments, or the
    constant ``command.*`` for ``context["seconds"]``."""
    command = _sub(params, "command")
    path = params.get("route", context.get("route"))
    if path is not None:
        if command:
            raise InputError(f"axes.command.{sorted(command)[0]}: a route and a command "
                             "cannot be combined (the route's segments set the command)")
        route = route_from_segments(context["routes"][path], source=path)
        seconds = context.get("seconds")
        return route, float(seconds) if seconds is not None else route.duration
    try:
        cmd = Command(**command).validate()
    except ValueError as e:
        raise InputError(f"command: {e}") from None
    seconds = float(context.get("seconds") or 10.0)
    return Route.constant(cmd, seconds), seconds


def sensors_of(params: Mapping[str, Any], context: Mapping[str, Any]) -> SensorConfig:
    """The simulated sensors of a walk row: the preset named by ``sensors`` (default
    ``ideal``) with the row's ``sensors.<field>`` fault overrides."""
    name = params.get("sensors", context.get("sensors", "ideal"))
    if name not in SENSOR_PRESETS:
        raise InputError(f"axes.sensors: {name!r} (expected one of {', '.join(SENSOR_PRESETS)})")
    preset = sensor_preset(name)
    faults = _sub(params, "sensors")
    if not faults:
        return preset
    try:
        return dataclasses.replace(preset, faults=dataclasses.replace(preset.faults, **faults))
    except (TypeError, ValueError) as e:
        key = sorted(faults)[0] if isinstance(e, TypeError) else str(e).split(":")[0]
        key = key.removeprefix("SensorFaults.")
        raise InputError(f"axes.sensors.{key}: {e}") from None


def cliff_options(params: Mapping[str, Any]) -> dict[str, Any]:
    """The keyword arguments of ``run_cliff`` set by the row (``height_m`` as a scene)."""
    from ..experiments.safety import cliff_scene

    opts = _sub(params, "cliff")
    if "height_m" in opts:
        opts["scene"] = cliff_scene(opts.pop("height_m"))
    return opts


def stairs_options(params: Mapping[str, Any]) -> dict[str, Any]:
    """The keyword arguments of ``run_stairs`` set by the row, over the stairs acceptance's
    (up, 0.10 m, 8 steps, 0.3 m/s, CBFs on)."""
    return {"direction": "up", "rise_m": 0.10, "steps": 8, "speed": 0.3, "cbf": True,
            **_sub(params, "stairs")}


def check_row(params: Mapping[str, Any], context: Mapping[str, Any]) -> None:
    """Builds every input of the row once; :class:`InputError` (or the builders' ValueError)
    naming the key if the row cannot run."""
    config_of(params, context)
    if context["experiment"] == "walk":
        scene_of(params, context)
        route_of(params, context)
        sensors_of(params, context)
    elif context["experiment"] == "stairs":
        from ..experiments.stairs import check_speed, stairs_scene

        opts = stairs_options(params)
        stairs_scene(opts["rise_m"], opts["direction"], steps=opts["steps"])
        check_speed(opts["speed"])
    else:
        from ..experiments.safety import cliff_route

        opts = cliff_options(params)
        cliff_route(opts.get("heading_deg", 0.0), opts.get("speed", 0.4),
                    approach_s=opts.get("approach_s", 4.0), left_s=opts.get("left_s", 5.5))
