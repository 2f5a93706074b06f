"""The package's layers import one way: no import circle anywhere in ``python/proprio_safe``, the
Go1 driver's layers in order, and the driver's import path free of MuJoCo and matplotlib.

The import graph is read from the source (``ast``), so every import counts, also the ones
inside functions: a lazy import still ties two modules together. An edge goes to the module
named (``from .a import b`` goes to ``a.b`` when that is a module, else to ``a``); the parent
packages Python initialises on the way are not edges.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = "proprio_safe"
ROOT = Path(__file__).resolve().parents[1] / "python" / PACKAGE


def package_modules() -> dict[str, Path]:
    """Module name -> source file, for every module of the package (the compiled core by its
    stub, ``_core.pyi``)."""
    out = {}
    for path in sorted([*ROOT.rglob("*.py"), *ROOT.rglob("*.pyi")]):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (anywhere in its body)."""
    modules = package_modules()
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        base = name if is_package else name.rpartition(".")[0]
        edges: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    parts = base.split(".")
                    anchor = ".".join(parts[: len(parts) - node.level + 1])
                    target = f"{anchor}.{node.module}" if node.module else anchor
                else:
                    target = node.module or ""
                targets = [
                    f"{target}.{alias.name}" if f"{target}.{alias.name}" in modules else target
                    for alias in node.names
                ]
            else:
                continue
            for target in targets:
                # "import a.b.c" imports a.b.c; keep the longest prefix that is a module
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    edges.add(target)
        graph[name] = edges
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle (a list of modules, first == last) per strongly connected component that has
    more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                components.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    cycles = []
    for component in components:
        members = set(component)
        path = [component[0]]  # walk inside the component back to its first module
        seen = {component[0]}
        while True:
            nxt = sorted(w for w in graph[path[-1]] if w in members)
            back = [w for w in nxt if w == path[0]]
            if back and len(path) > 1:
                cycles.append([*path, path[0]])
                break
            step = next((w for w in nxt if w not in seen), None)
            if step is None:  # dead end in this walk: report the component as it is
                cycles.append([*component, component[0]])
                break
            path.append(step)
            seen.add(step)
    return cycles


def test_the_import_graph_sees_relative_lazy_and_absolute_imports() -> None:
    graph = import_graph()
    assert "proprio_safe.config" in graph["proprio_safe.route"]  # from .config import ...
    assert "proprio_safe.go1.logs.replay" in graph["proprio_safe.cli.replay"]  # in a function
    assert "proprio_safe.cli.walk" in graph["proprio_safe.cli.demo"]
    assert "proprio_safe.go1.protocol.wire" in graph["proprio_safe.go1.protocol.codec"]


def test_the_cycle_finder_names_a_cycle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(graph) == [["a", "b", "c", "a"]]
    assert import_cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle_in_the_package() -> None:
    cycles = import_cycles(import_graph())
    assert not cycles, "import circles: " + "; ".join(" -> ".join(c) for c in cycles)


#: What each layer of the Go1 driver may import from the rest of ``proprio_safe.go1``; outside
#: the driver, only the controller-side modules listed in ``DRIVER_MAY_IMPORT`` (the emulator
#: also the simulator).
GO1_LAYERS = {
    "protocol": set(),
    "link": {"protocol"},
    "safety": {"protocol"},
    "logs": {"protocol", "link"},
    "runner": {"protocol", "link", "safety", "logs"},
    "emulator": {"protocol", "link", "logs", "runner"},
}
DRIVER_MAY_IMPORT = {"proprio_safe", "proprio_safe.lowlevel", "proprio_safe.config",
                     "proprio_safe.controller", "proprio_safe.estimation", "proprio_safe.route",
                     "proprio_safe.jsonio", "proprio_safe.errors"}


@pytest.mark.parametrize("layer", sorted(GO1_LAYERS))
def test_go1_layers_import_one_way(layer: str) -> None:
    prefix = f"{PACKAGE}.go1.{layer}"
    wrong = []
    for module, targets in import_graph().items():
        if module != prefix and not module.startswith(prefix + "."):
            continue
        for target in sorted(targets):
            if target.startswith(f"{PACKAGE}.go1."):
                other = target.split(".")[2]
                if other != layer and other not in GO1_LAYERS[layer]:
                    wrong.append(f"{module} -> {target}")
            elif target == f"{PACKAGE}.go1":
                wrong.append(f"{module} -> {target} (import the layer, not the package)")
            elif target not in DRIVER_MAY_IMPORT and not (
                layer == "emulator" and target.startswith(f"{PACKAGE}.sim")
            ):
                wrong.append(f"{module} -> {target}")
    assert not wrong, f"{layer} imports against the layer order: " + ", ".join(wrong)


def test_importing_the_go1_driver_loads_neither_mujoco_nor_matplotlib() -> None:
    code = (
        "import sys, proprio_safe.go1, proprio_safe.go1.runner.onboard, "
        "proprio_safe.go1.logs.replay, proprio_safe.go1.link.connection; "
        "print(sorted(m for m in ('mujoco', 'matplotlib', 'scipy', 'qpsolvers', 'osqp') "
        "if m in sys.modules))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_the_emulator_is_still_reachable_from_the_driver_package_on_demand() -> None:
    code = ("import sys, proprio_safe.go1 as go1; assert 'mujoco' not in sys.modules; "
            "E = go1.Go1Emulator; assert 'mujoco' in sys.modules; print(E.__module__)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "proprio_safe.go1.emulator.server"
