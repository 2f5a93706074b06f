"""Another build's MPC, loaded beside today's in one process, for side-by-side benchmarks.

``--baseline NAME=PYTHONPATH`` names a checkout whose ``PYTHONPATH/proprio_safe/_core.abi3.so``
is a built core (e.g. an older commit). Its extension is loaded under its own module name
(``proprio_safe_<NAME>._core``), so its ``Mpc`` and today's solve the same instances alternately,
instance by instance, on the same clock. Only the compiled core is loaded; none of that tree's
Python runs.

The ``Mpc`` constructor changed over time; :func:`baseline_mpc` adapts to both forms it had:
keyword arguments per MPC parameter (up to d103821: ``Mpc(horizon=..., mass=..., ...)``) and one
configuration dict (later: ``Mpc({"mpc": {...}})``, mass and inertia from the robot model). The
baseline gets today's QP parameters (:class:`~proprio_safe.mpc_reference.MpcParams`, tol,
max_iter), so both builds solve the same problem; a parameter it does not take is reported.
"""

from __future__ import annotations

import argparse
import importlib.machinery
import importlib.util
import inspect
import re
from dataclasses import dataclass, fields
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from proprio_safe.mpc_reference import MpcParams


@dataclass(frozen=True)
class Baseline:
    """A named build: ``core`` is its loaded ``_core`` module, ``path`` the extension file."""

    name: str
    path: Path
    core: ModuleType


def parse_baseline(text: str) -> tuple[str, Path]:
    """``NAME=PYTHONPATH`` -> (name, path of ``proprio_safe/_core.abi3.so`` under it); an
    argparse type (raises ``ArgumentTypeError`` naming what is wrong)."""
    name, sep, root = text.partition("=")
    if not sep or not re.fullmatch(r"[A-Za-z0-9_]+", name) or not root:
        raise argparse.ArgumentTypeError(
            f"--baseline {text!r}: expected NAME=PYTHONPATH, NAME of letters, digits or _")
    so = Path(root) / "proprio_safe" / "_core.abi3.so"
    if not so.is_file():
        raise argparse.ArgumentTypeError(f"--baseline {text!r}: no built core at {so}")
    return name, so


def load_baseline(name: str, so: Path) -> Baseline:
    """Loads the extension ``so`` as ``proprio_safe_<name>._core`` (PyO3 finds its init
    function by the last name component, ``_core``)."""
    mod_name = f"proprio_safe_{name}._core"
    loader = importlib.machinery.ExtensionFileLoader(mod_name, str(so))
    spec = importlib.util.spec_from_file_location(mod_name, str(so), loader=loader)
    if spec is None:
        raise ImportError(f"baseline {name}: cannot load {so}")
    core = importlib.util.module_from_spec(spec)
    loader.exec_module(core)
    return Baseline(name, so, core)


def _takes_keywords(core: ModuleType) -> bool:
    """True when ``core.Mpc`` takes one keyword per parameter (the d103821 form)."""
    sig = getattr(core.Mpc, "__text_signature__", None) or ""
    if "horizon" in sig:
        return True
    try:
        return "horizon" in inspect.signature(core.Mpc).parameters
    except (TypeError, ValueError):
        return False


def baseline_mpc(core: ModuleType, params: MpcParams, solver: dict[str, Any]
                 ) -> tuple[Any, list[str]]:
    """A ``core.Mpc`` on today's QP parameters ``params`` and solver settings ``solver``
    (``tol``, ``max_iter``). Returns (mpc, the parameters it did not take, by name)."""
    values = {f.name: getattr(params, f.name) for f in fields(params)} | solver
    values["inertia"] = np.asarray(values["inertia"], dtype=float)
    values["q_weights"] = list(values["q_weights"])
    if _takes_keywords(core):
        sig = core.Mpc.__text_signature__ or ""
        accepted = {k for k in values if re.search(rf"\b{k}\b", sig)}
        mpc = core.Mpc(**{k: values[k] for k in accepted})
        return mpc, sorted(set(values) - accepted)
    # the dict form: mass and inertia come from the robot model, the rest from [mpc]/[safety]
    probe = core.Mpc().config()
    cfg: dict[str, dict[str, Any]] = {}
    for table in ("mpc", "safety"):
        keys = probe.get(table, {})
        cfg[table] = {k: values[k] for k in values if k in keys}
    if "formulation" in probe.get("mpc", {}):
        cfg["mpc"]["formulation"] = "full"
    mpc = core.Mpc(cfg)
    taken = set(cfg["mpc"]) | set(cfg["safety"])
    return mpc, sorted(set(values) - taken - {"mass", "inertia"})
