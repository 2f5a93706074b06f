"""The side-by-side machinery of the MPC benchmarks: another build's core loaded beside today's
(benches/common/baseline.py) and the peers' reduced QP (benches/bench_qp_peers.py).

The baseline here is this tree's own core loaded a second time: it must solve every instance
exactly as today's full formulation does, which checks the loading, the parameter hand-over
and the side-by-side rows without depending on a second checkout.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

import proprio_safe
from proprio_safe import _core
from proprio_safe.mpc_reference import MpcParams

BENCHES = Path(__file__).resolve().parents[1] / "benches"
sys.path.insert(0, str(BENCHES))
from common.baseline import baseline_mpc, load_baseline, parse_baseline  # noqa: E402

_spec = importlib.util.spec_from_file_location("bench_qp_peers", BENCHES / "bench_qp_peers.py")
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
sys.modules["bench_qp_peers"] = bench  # dataclasses look their module up here
_spec.loader.exec_module(bench)

TREE = str(Path(proprio_safe.__file__).resolve().parents[1])


@pytest.fixture(scope="module")
def twin():
    """Today's core loaded again as a baseline, on today's full-formulation parameters."""
    full = _core.Mpc({"mpc": {"formulation": "full"}})
    cfg = full.config()["mpc"]
    params = MpcParams.of(full)
    name, so = parse_baseline(f"twin={TREE}")
    core = load_baseline(name, so).core
    mpc, not_taken = baseline_mpc(core, params, {"tol": cfg["tol"], "max_iter": cfg["max_iter"]})
    return full, mpc, not_taken, params


def test_parse_baseline_names_a_bad_argument(tmp_path):
    for text in ("noequals", "bad name=/x", "x="):
        with pytest.raises(argparse.ArgumentTypeError, match="NAME=PYTHONPATH"):
            parse_baseline(text)
    with pytest.raises(argparse.ArgumentTypeError, match="no built core"):
        parse_baseline(f"empty={tmp_path}")


def test_a_baseline_core_takes_every_parameter_and_solves_like_todays_full_formulation(twin):
    full, mpc, not_taken, params = twin
    assert not_taken == []
    for inst in bench.make_instances(6, 3, params):  # trot, walk and pace, CBF rows or not
        kw = inst.problem.solve_kwargs()
        a, b = full.solve(**kw), mpc.solve(**kw)
        assert b["status"] == a["status"] == "Solved"
        np.testing.assert_allclose(b["forces"], a["forces"], atol=1e-9)


def test_reduced_qp_u0_layout_gives_the_sparse_formulations_forces():
    sparse = _core.Mpc({"mpc": {"formulation": "sparse"}})
    horizon = int(sparse.config()["mpc"]["horizon"])
    for inst in bench.make_instances(6, 1, MpcParams.of(sparse)):
        out = sparse.solve(**inst.problem.solve_kwargs())
        stance0 = np.asarray(inst.problem.contact[0])
        qp = bench.convert_qp(sparse.qp_data(), horizon, stance0)
        z = bench.reference_solution(qp)
        assert z is not None
        f = qp.forces(z)
        np.testing.assert_allclose(f, out["forces"], atol=1e-2)
        assert np.all(f[~stance0] == 0.0)  # legs in swing have no force variable


def test_run_reports_the_baseline_and_the_peers_on_both_qps(twin):
    _, mpc, _, params = twin
    result = bench.run(bench.make_instances(2, 0, params), [bench.PEERS["clarabel"]], warmup=1,
                       baselines={"twin": mpc})
    rows = result["rows"]
    assert rows["twin"]["agree"] == 2 and rows["twin"]["failed"] == 0
    assert rows["clarabel"]["agree"] == 2
    assert rows["clarabel" + bench.REDUCED]["agree"] == 2
    assert result["fastest"]["fastest_peer_reduced"] == "clarabel" + bench.REDUCED
    assert result["fastest"]["baselines"]["twin"]["baseline_agree"] == 2
