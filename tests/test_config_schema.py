"""The configuration has one schema, the core's: Python's defaults are the core's, every key
round-trips TOML -> Python -> Rust -> Python, unknown keys fail the same way on every path, and
the values that used to disagree between the copies are settled (docs/configuration.md)."""

import ast
import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from proprio_safe import _core, errors
from proprio_safe import config as config_module
from proprio_safe.config import (
    SECTIONS,
    ConfigError,
    ControllerConfig,
    MpcConfig,
    config_from_dict,
    load_config,
    schema,
)
from proprio_safe.controller import Command

SCHEMA = schema()
KEYS = [(t, k) for t, keys in SCHEMA.items() for k in keys]


def _section(cfg, table):
    return cfg if table == "" else getattr(cfg, table)


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    return "[" + ", ".join(_toml_value(x) for x in v) + "]"


def _write_toml(path, table, values):
    lines = [] if table == "" else [f"[{table}]"]
    lines += [f"{k} = {_toml_value(v)}" for k, v in values.items()]
    path.write_text("\n".join(lines) + "\n")


def test_python_dataclasses_have_the_cores_keys_and_defaults():
    cfg = ControllerConfig()
    tables = {"": ControllerConfig, **SECTIONS}
    assert set(tables) == set(SCHEMA)
    for table, cls in tables.items():
        names = [f.name for f in dataclasses.fields(cls) if f.name not in SECTIONS]
        assert names == list(SCHEMA[table]), table
        for key, spec in SCHEMA[table].items():
            assert getattr(_section(cfg, table), key) == spec["default"], f"{table}.{key}"
    assert _core.normalize_config(cfg.to_dict()) == _core.normalize_config()


def test_the_python_tables_state_no_default_of_their_own():
    """Every field of a configuration table is declared ``= _CORE`` (the core's default) or is
    a sub-table: no number, name or flag of the schema is written again in Python."""
    tree = ast.parse(Path(config_module.__file__).read_text())
    tables = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and any(
            isinstance(b, ast.Name) and b.id == "_Table" for b in node.bases
        ):
            tables[node.name] = [s for s in node.body if isinstance(s, ast.AnnAssign)]
    expected = {cls.__name__ for cls in SECTIONS.values()} | {"ControllerConfig"}
    assert set(tables) == expected
    for name, rows in tables.items():
        for row in rows:
            v = row.value
            core = isinstance(v, ast.Name) and v.id == "_CORE"
            sub_table = isinstance(v, ast.Call) and ast.unparse(v.func) == "field"
            assert core or sub_table, f"{name}.{ast.unparse(row.target)} = {ast.unparse(v)}"


def _changed_values(table, key):
    """Values of ``table.key`` other than its default that the core accepts alone (partner keys
    of a cross-field rule changed along)."""
    spec = SCHEMA[table][key]
    d = spec["default"]
    if table == "contact" and key in ("k_pos", "k_force"):
        return {"k_pos": 0.3, "k_force": 0.7}
    if spec["kind"] == "bool":
        return {key: not d}
    if spec["kind"] == "choice":
        return {key: next(c for c in spec["choices"] if c != d)}
    if spec["kind"] == "optional_int":
        return {key: 2}
    if spec["kind"] == "floats":
        return {key: [0.5 * x + 1.0 for x in d]}
    lo, hi = spec["bounds"]
    for c in (d * 1.1, d * 0.9, d + 1, d - 1, 0.5 * (lo + hi), lo + 0.25 * (hi - lo)):
        c = round(c) if spec["kind"] == "int" else c
        if c == d:
            continue
        try:
            _core.normalize_config({table: {key: c}} if table else {key: c})
        except ConfigError:
            continue
        return {key: c}
    raise AssertionError(f"no accepted value for {table}.{key}")


@pytest.mark.parametrize("table, key", KEYS, ids=[f"{t or 'top'}.{k}" for t, k in KEYS])
def test_every_key_round_trips_toml_python_rust_python(tmp_path, table, key):
    values = _changed_values(table, key)
    path = tmp_path / "c.toml"
    _write_toml(path, table, values)
    cfg = load_config(path)  # TOML -> Python
    for k, v in values.items():
        got = getattr(_section(cfg, table), k)
        assert got == (tuple(v) if isinstance(v, list) else v), f"{table}.{k}"
    running = _core.Controller(cfg.to_dict()).config()  # Python -> Rust -> Python
    for k, v in values.items():
        got = (running[table] if table else running)[k]
        assert got == (tuple(v) if isinstance(v, list) else v), f"{table}.{k}"
    assert config_from_dict(running) == cfg


UNKNOWN = "mpc.horizn: unknown key (expected one of horizon, dt, q_weights,"


def test_an_unknown_key_gives_the_same_named_error_on_every_path(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[mpc]\nhorizn = 3\n")
    data = {"mpc": {"horizn": 3}}
    paths = {
        "toml file": lambda: load_config(path),
        "config_from_dict": lambda: config_from_dict(data),
        "ControllerConfig.from_dict": lambda: ControllerConfig.from_dict(data),
        "ControllerConfig.replace": lambda: ControllerConfig().replace(mpc={"horizn": 3}),
        "_core.normalize_config": lambda: _core.normalize_config(data),
        "_core.Controller": lambda: _core.Controller(data),
        "_core.Proprioception": lambda: _core.Proprioception(data),
        "_core.Mpc": lambda: _core.Mpc(data),
        "_core.Estimator": lambda: _core.Estimator(data),
        "_core.TerrainMap": lambda: _core.TerrainMap(data),
        "MpcConfig constructor": lambda: MpcConfig(horizn=3),
        "dataclasses.replace": lambda: dataclasses.replace(MpcConfig(), horizn=3),
    }
    for name, call in paths.items():
        with pytest.raises(errors.ConfigError) as info:
            call()
        assert UNKNOWN in str(info.value), name
    with pytest.raises(ConfigError, match=r"^fast_mode: unknown key \(expected one of"):
        ControllerConfig().replace(fast_mode=True)
    with pytest.raises(ConfigError, match=r"^fast_mode: unknown key \(expected one of"):
        ControllerConfig(fast_mode=True)
    for table, cls in SECTIONS.items():
        with pytest.raises(ConfigError, match=rf"^{table}\.nope: unknown key \(expected one of"):
            cls(nope=1)


def test_max_iter_is_100_everywhere_the_value_the_walks_ran_with():
    assert ControllerConfig().mpc.max_iter == 100
    assert SCHEMA["mpc"]["max_iter"]["default"] == 100
    assert _core.Mpc().config()["mpc"]["max_iter"] == 100


def test_horizon_bounds_are_the_solvers_1_to_200_on_every_path():
    assert ControllerConfig.from_dict({"mpc": {"horizon": 200}}).mpc.horizon == 200
    for bad in (0, 201):
        with pytest.raises(ConfigError, match=r"mpc\.horizon: value .* is outside \[1, 200\]"):
            ControllerConfig.from_dict({"mpc": {"horizon": bad}})
    with pytest.raises(ConfigError, match=r"mpc\.horizon: value 201 is outside \[1, 200\]"):
        _core.Mpc({"mpc": {"horizon": 201}})


def test_mu_bounds_are_0_to_3_on_every_path():
    assert ControllerConfig.from_dict({"mpc": {"mu": 3.0}}).mpc.mu == 3.0
    for bad in (0.0, 3.5):
        with pytest.raises(ConfigError, match=r"mpc\.mu: value .* is outside \(0, 3\]"):
            ControllerConfig.from_dict({"mpc": {"mu": bad}})
    with pytest.raises(ConfigError, match=r"mpc\.mu: value 3\.5 is outside \(0, 3\]"):
        _core.Mpc({"mpc": {"mu": 3.5}})


def test_duty_range_is_the_gait_schedulers_for_every_gait():
    for gait in ("trot", "walk", "pace", "bound"):
        for ok in (0.05, 0.1, 0.95):
            cfg = ControllerConfig.from_dict({"gait": {f"{gait}_duty": ok}})
            assert getattr(cfg.gait, f"{gait}_duty") == ok
        for bad in (0.04, 0.96):
            with pytest.raises(ConfigError, match=rf"gait\.{gait}_duty: value"):
                ControllerConfig.from_dict({"gait": {f"{gait}_duty": bad}})


def test_command_defaults_to_trotting_in_place_in_python_and_in_the_core():
    assert Command().gait == _core.command_defaults()["gait"] == "trot"
    assert dataclasses.asdict(Command()) == _core.command_defaults()


def test_renamed_keys_reach_their_places_in_the_core():
    cfg = ControllerConfig.from_dict(
        {"swing": {"raibert_gain": 0.2}, "estimator": {"map_size": 6.0}}
    )
    running = _core.Controller(cfg.to_dict()).config()
    assert running["swing"]["raibert_gain"] == 0.2
    assert running["estimator"]["map_size"] == 6.0
    with pytest.raises(ConfigError, match=r"swing\.velocity_gain_s: unknown key"):
        ControllerConfig.from_dict({"swing": {"velocity_gain_s": 0.2}})
    with pytest.raises(ConfigError, match=r"estimator\.length_x: unknown key"):
        ControllerConfig.from_dict({"estimator": {"length_x": 6.0}})


def test_mpc_mass_and_inertia_default_to_the_robot_models_composite():
    mass, _, inertia = _core.composite_inertia(np.tile([0.0, 0.9, -1.8], 4))
    assert ControllerConfig().mass == mass == pytest.approx(13.100, abs=5e-4)
    mpc = _core.Mpc()
    assert mpc.config()["mass"] == mass
    np.testing.assert_array_equal(mpc.inertia, inertia)


def test_exception_classes_share_the_package_base_and_keep_value_error():
    assert errors.ConfigError is ConfigError is _core.ConfigError
    for cls in (errors.ConfigError, errors.InputError):
        assert issubclass(cls, errors.ProprioSafeError) and issubclass(cls, ValueError)
    assert issubclass(errors.SolverError, errors.ProprioSafeError)
    assert not issubclass(errors.SolverError, ValueError)
    with pytest.raises(errors.ConfigError, match=r"mpc\.tol: value"):
        _core.Controller({"mpc": {"tol": math.nan}})


def test_a_non_finite_sensor_reading_is_an_input_error_naming_the_index():
    c = _core.Controller()
    q = np.tile([0.0, 0.9, -1.8], 4)
    c.reset([1.0, 0.0, 0.0, 0.0], q, [0.0, 0.0, 0.3])
    bad = q.copy()
    bad[5] = math.nan
    state = SimpleNamespace(quaternion=[1, 0, 0, 0], gyroscope=np.zeros(3),
                            accelerometer=[0, 0, 9.81], q=bad, dq=np.zeros(12),
                            foot_force=np.zeros(4))  # the core reads the fields by attribute
    with pytest.raises(errors.InputError, match=r"low_state\.q\[5\]: value NaN"):
        c.step(state, Command())


def test_wrong_kinds_are_config_errors_naming_the_key():
    for data, needle in (
        ({"mpc": {"horizon": 2.5}}, "mpc.horizon: expected an integer, got 2.5"),
        ({"safety": {"global_cbf": 1}}, "safety.global_cbf: expected true or false, got 1"),
        ({"estimator": {"mode": 3}}, "estimator.mode: expected a string, got 3"),
        ({"mpc": {"q_weights": [1.0] * 11}}, "mpc.q_weights: got 11 values, expected 12"),
    ):
        with pytest.raises(ConfigError) as info:
            _core.normalize_config(data)
        assert needle in str(info.value)


@pytest.mark.parametrize(
    "module, name, base",
    [
        ("proprio_safe.cli.args", "UsageError", ValueError),
        ("proprio_safe.lowlevel", "LowLevelError", ValueError),
        ("proprio_safe.sim.go1sim", "SimulationDivergedError", RuntimeError),
        ("proprio_safe.sim.instrument", "ModelAdaptError", ValueError),
        ("proprio_safe.sim.terrain.errors", "SceneError", ValueError),
        ("proprio_safe.route", "RouteError", ValueError),
        ("proprio_safe.go1.logs.replay", "ReplayError", ValueError),
        ("proprio_safe.go1.logs.log", "LogFormatError", ValueError),
        ("proprio_safe.go1.runner.realtime", "RealtimeSetupError", RuntimeError),
        ("proprio_safe.go1.safety.sdk", "UnsafeCommandError", ValueError),
        ("proprio_safe.go1.protocol.wire", "ProtocolError", ValueError),
        ("proprio_safe.jsonio", "JsonValueError", ValueError),
        ("proprio_safe.campaign.spec", "SpecError", ValueError),
    ],
)
def test_the_packages_exception_classes_derive_from_the_base(module, name, base):
    import importlib

    cls = getattr(importlib.import_module(module), name)
    assert issubclass(cls, errors.ProprioSafeError) and issubclass(cls, base)


def test_every_exception_class_the_package_defines_derives_from_the_base():
    import importlib
    import inspect
    import pkgutil

    import proprio_safe

    outside = []
    for info in pkgutil.walk_packages(proprio_safe.__path__, "proprio_safe."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, cls in vars(module).items():
            if (inspect.isclass(cls) and issubclass(cls, BaseException)
                    and cls.__module__ == info.name
                    and not issubclass(cls, errors.ProprioSafeError)):
                outside.append(f"{info.name}.{name}")
    assert not outside, f"exception classes not derived from ProprioSafeError: {outside}"
