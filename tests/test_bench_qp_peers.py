"""The peer benchmark's QP conversion: the converted QP is the one the Rust MPC solved.

These check the conversion (the solutions of the converted QP match the Rust forces and the raw
cone form), not speed.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import clarabel
import numpy as np
import pytest

from proprio_safe import _core

BENCH = Path(__file__).resolve().parents[1] / "benches" / "bench_qp_peers.py"
_spec = importlib.util.spec_from_file_location("bench_qp_peers", BENCH)
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
sys.modules["bench_qp_peers"] = bench  # dataclasses look their module up here
_spec.loader.exec_module(bench)

INSTANCES = (1, 3)
"""walk with CBF rows, trot without (indices into make_instances(4, seed 0))."""


@pytest.fixture(scope="module")
def solved() -> list[tuple[dict, dict, object]]:
    """(Rust output, raw qp_data, converted QP) for the two test instances."""
    mpc = _core.Mpc({"mpc": {"formulation": "full"}})
    params = bench.MpcParams.of(mpc)
    instances = bench.make_instances(4, 0, params)
    out = []
    for i in INSTANCES:
        res = mpc.solve(**instances[i].problem.solve_kwargs())
        raw = mpc.qp_data()
        out.append((res, raw, bench.convert_qp(raw, int(mpc.config()["mpc"]["horizon"]))))
    return out


def test_converted_qp_solved_by_qpsolvers_clarabel_gives_the_rust_forces(solved):
    for res, _, qp in solved:
        assert res["status"] == "Solved"
        sol = bench._qpsolvers_solution(qp, "clarabel", **bench.REF_SETTINGS)
        assert sol.found
        np.testing.assert_allclose(qp.forces(sol.x), res["forces"], atol=1e-2)


def test_converted_qp_has_the_solution_of_the_raw_cone_form(solved):
    for _, raw, qp in solved:
        P = bench._csc(raw["P"])
        A = bench._csc(raw["A"])
        cones = [
            clarabel.ZeroConeT(raw["zero_cone"]),
            clarabel.NonnegativeConeT(raw["nonneg_cone"]),
        ]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        direct = clarabel.DefaultSolver(P, raw["q"], A, raw["b"], cones, settings).solve()
        assert str(direct.status) == "Solved"
        z_direct = np.asarray(direct.x)
        # 1/2 z'Pz from the upper triangle alone: z'(P_u z) counts the diagonal twice.
        raw_obj = z_direct @ (P @ z_direct) - 0.5 * P.diagonal() @ z_direct**2 + raw["q"] @ z_direct
        z_conv = bench.reference_solution(qp)
        assert z_conv is not None
        assert qp.objective(z_conv) == pytest.approx(raw_obj, rel=1e-6, abs=1e-6)
        np.testing.assert_allclose(qp.forces(z_conv), qp.forces(z_direct), atol=1e-2)
        # The converted constraints hold at the raw form's solution (and so describe the same set).
        assert np.max(np.abs(qp.A_eq @ z_direct - qp.b_eq)) < 1e-6
        assert np.max(qp.G @ z_direct - qp.h) < 1e-6
        assert np.max(qp.lb - z_direct) < 1e-6


@pytest.mark.parametrize("name", [n for n in bench.PEERS if n != "clarabel"])
def test_each_installed_peer_returns_the_rust_forces_on_the_converted_qp(solved, name):
    peer = bench.PEERS[name]
    reason = bench.availability(peer)
    if reason is not None:
        pytest.skip(f"{name}: {reason}")
    res, _, qp = solved[1]
    out = peer.solve(qp)
    assert out.z is not None, f"{name} failed"
    assert out.solve_s > 0
    z_ref = bench.reference_solution(qp)
    c = bench.check(qp, out.z, qp.objective(z_ref), res["forces"])
    assert c["force_err"] <= bench.FORCE_ATOL
    assert c["violation"] <= 1e-5


def test_single_coefficient_rows_become_the_tightest_bound_and_infeasible_empty_rows_raise():
    # One variable, rows: -z <= 1 (z >= -1), -2 z <= 0 (z >= 0), 0 z <= 1 (empty, dropped).
    qp = {
        "P": {"data": [2.0], "indices": [0], "indptr": [0, 1], "shape": (1, 1)},
        "q": np.array([1.0]),
        "A": {"data": [-1.0, -2.0, 0.0], "indices": [0, 1, 2], "indptr": [0, 3], "shape": (3, 1)},
        "b": np.array([1.0, 0.0, 1.0]),
        "zero_cone": 0,
        "nonneg_cone": 3,
    }
    conv = bench.convert_qp(qp, horizon=10)
    assert conv.lb.tolist() == [0.0] and conv.ub.tolist() == [np.inf]
    assert conv.G.shape == (0, 1) and conv.force_index is None
    qp["b"] = np.array([1.0, 0.0, -1.0])  # 0 z <= -1 cannot hold
    with pytest.raises(ValueError, match="empty rows"):
        bench.convert_qp(qp, horizon=10)


def test_walk_support_keeps_three_feet_down_and_trot_pairs_diagonals():
    walk = bench.gait_contact("walk", 10, 3)
    assert (walk.sum(axis=1) == 3).all()
    trot = bench.gait_contact("trot", 10, 0)
    assert (trot[:, 0] == trot[:, 3]).all() and (trot[:, 0] != trot[:, 1]).all()
    with pytest.raises(ValueError, match="gait"):
        bench.gait_contact("gallop", 10, 0)


def test_run_reports_agreement_and_a_fastest_peer_verdict():
    params = bench.MpcParams.of(_core.Mpc())
    result = bench.run(bench.make_instances(2, 0, params), [bench.PEERS["clarabel"]], warmup=1)
    rows = result["rows"]
    assert rows["rust"]["agree"] == 2 and rows["clarabel"]["agree"] == 2
    assert rows["clarabel"]["failed"] == 0 and rows["clarabel"]["median_ms"] > 0
    assert result["fastest"]["fastest_peer"] == "clarabel"
