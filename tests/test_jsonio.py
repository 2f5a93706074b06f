"""The strict JSON writer (:mod:`proprio_safe.jsonio`): standard JSON only, errors naming the
path of the bad value, and a stable layout."""

from __future__ import annotations

import json
import math
from enum import Enum, IntEnum
from pathlib import Path

import numpy as np
import pytest

from proprio_safe.jsonio import JsonValueError, dumps, to_json_value, write_json


def strict_load(path: Path) -> object:
    def reject(token: str) -> None:
        raise AssertionError(f"non-standard JSON constant {token}")

    return json.loads(path.read_text(), parse_constant=reject)


@pytest.mark.parametrize(
    ("data", "where"),
    [
        ({"a": math.nan}, "$.a"),
        ({"mpc": {"solve_ms": [1.0, math.inf]}}, "$.mpc.solve_ms[1]"),
        ({"x": np.array([[0.0, 1.0], [np.nan, 2.0]])}, "$.x[1][0]"),
        ({"y": np.float32(-np.inf)}, "$.y"),
        ([{"k": (1.0, float("nan"))}], "$[0].k[1]"),
    ],
)
def test_a_non_finite_number_is_an_error_naming_its_path(data: object, where: str,
                                                         tmp_path: Path) -> None:
    out = tmp_path / "x.json"
    with pytest.raises(JsonValueError, match=r"not a finite number") as info:
        write_json(out, data)
    assert str(info.value).startswith(f"{where}: ") and info.value.where == where
    assert not out.exists()  # nothing half-written


def test_non_finite_as_null_is_the_callers_explicit_choice(tmp_path: Path) -> None:
    out = write_json(tmp_path / "sub" / "x.json",
                     {"a": math.nan, "b": [1.0, math.inf], "c": {"d": np.float64(2.0)}},
                     non_finite="null")
    assert strict_load(out) == {"a": None, "b": [1.0, None], "c": {"d": 2.0}}


def test_numpy_tuples_sets_paths_and_int_enums_become_plain_json() -> None:
    class Level(IntEnum):
        LOW = 1

    value = {"arr": np.arange(3, dtype=np.int16), "flag": np.bool_(True), "t": (1, 2),
             "s": {"b", "a"}, "p": Path("out/x.json"), "level": Level.LOW, 7: "int key",
             "scalar": np.array(0.5)}
    assert to_json_value(value) == {"arr": [0, 1, 2], "flag": True, "t": [1, 2],
                                    "s": ["a", "b"], "p": "out/x.json", "level": 1,
                                    "7": "int key", "scalar": 0.5}


@pytest.mark.parametrize(
    ("data", "where", "what"),
    [
        ({"a": {"b": object()}}, "$.a.b", "object has no JSON counterpart"),
        ({(1, 2): 3}, "$", "key (1, 2)"),
        ({"e": Enum("Color", "RED").RED}, "$.e", "Enum"),
    ],
)
def test_a_value_json_cannot_hold_is_an_error_naming_its_path_and_type(
    data: object, where: str, what: str
) -> None:
    with pytest.raises(JsonValueError) as info:
        dumps(data)
    assert str(info.value).startswith(f"{where}: ") and what in str(info.value)


def test_layout_is_stable_sorted_keys_fixed_indent_and_a_final_newline(tmp_path: Path) -> None:
    a = write_json(tmp_path / "a.json", {"b": 1, "a": [1.5, None]})
    b = write_json(tmp_path / "b.json", dict(reversed(list({"b": 1, "a": [1.5, None]}.items()))))
    expected = b'{\n  "a": [\n    1.5,\n    null\n  ],\n  "b": 1\n}\n'
    assert a.read_bytes() == b.read_bytes() == expected
    assert dumps({"b": 1, "a": 2}, indent=None) == '{"a": 2, "b": 1}'


def test_an_unknown_non_finite_policy_is_an_error_naming_it() -> None:
    with pytest.raises(ValueError, match="non_finite 'zero'"):
        dumps({}, non_finite="zero")  # type: ignore[arg-type]


#: json.dumps outside jsonio that does not write a JSON file: TOML basic strings quoted with
#: JSON's string escapes (a subset of TOML's); the runner-tick and walk benches' worker pipes,
#: which must also run against an old tree that has no jsonio (their summary files go through
#: jsonio).
NOT_JSON_OUTPUT = {"sim/terrain/toml_io.py", "campaign/templates.py",
                   "benches/bench_runner_tick.py", "benches/bench_walk.py"}


def test_every_json_the_package_and_the_benchmarks_write_goes_through_jsonio() -> None:
    import ast

    repo = Path(__file__).resolve().parents[1]
    root = repo / "python" / "proprio_safe"
    calls = []
    for path in sorted([*root.rglob("*.py"), *(repo / "benches").rglob("*.py")]):
        rel = path.relative_to(root if path.is_relative_to(root) else repo).as_posix()
        if rel == "jsonio.py" or rel in NOT_JSON_OUTPUT:
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Attribute) and node.attr in ("dump", "dumps")
                    and isinstance(node.value, ast.Name) and node.value.id == "json"):
                calls.append(f"{rel}:{node.lineno}")
    assert not calls, f"JSON written around proprio_safe.jsonio: {calls}"
