"""The Rust MPC (``_core.Mpc``) against the independent NumPy/SciPy reference QP solved through
qpsolvers (clarabel and osqp backends), plus the binding's input checks."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
import warnings

import numpy as np
import pytest
import scipy.sparse as sp

from proprio_safe import _core
from proprio_safe.mpc_reference import (
    MpcParams,
    MpcProblem,
    build_qp,
    plane_rotation,
    random_problem,
    solve_reference,
)

# The cost is very flat along internal forces (R = 1e-5 against Q up to 200), so forces agree
# to 1e-3 only when both solvers converge tightly; the comparison runs the Rust MPC at tol 1e-10.
# The reference builds the full formulation's QP; the Rust side is compared on that one (the
# reduced formulations are compared with it in test_reduced_formulations_*).
FULL = {"mpc": {"formulation": "full"}}
TIGHT = {"mpc": {"tol": 1e-10, "max_iter": 200, "formulation": "full"}}
REF_TIGHT = {"tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11}
N = 10
DT = 0.034
HEIGHT = 0.3
LEVERS = np.array(
    [[sx * 0.19, sy * 0.13, -HEIGHT] for sx, sy in [(1, -1), (1, 1), (-1, -1), (-1, 1)]]
)


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Relative difference of two force sets, normalised by max(|b|, 1 N)."""
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1.0))


def wrench(forces: np.ndarray, levers: np.ndarray) -> np.ndarray:
    """Net force and torque about the COM of the four foot forces."""
    return np.concatenate([forces.sum(0), np.cross(levers, forces).sum(0)])


def solve_rust(mpc: _core.Mpc, problem: MpcProblem) -> dict:
    out = mpc.solve(**problem.solve_kwargs())
    assert np.all(np.isfinite(out["forces"]))
    return out


def solved(out: dict) -> bool:
    return out["status"] in ("Solved", "AlmostSolved")


def standing_problem(**changes) -> MpcProblem:
    x0 = np.zeros(12)
    x0[5] = HEIGHT
    base = MpcProblem(
        x0=x0,
        x_ref=np.tile(x0, (N, 1)),
        foot_lever=np.tile(LEVERS, (N, 1, 1)),
        contact=np.ones((N, 4), dtype=bool),
        plane_normal=np.array([0.0, 0.0, 1.0]),
        plane_d=0.0,
    )
    return dataclasses.replace(base, **changes)


def walking_reference(speed: np.ndarray) -> np.ndarray:
    x_ref = np.zeros((N, 12))
    x_ref[:, 5] = HEIGHT
    for k in range(N):
        x_ref[k, 3:5] = speed * DT * (k + 1)
        x_ref[k, 9:11] = speed
    return x_ref


def trot_contacts() -> np.ndarray:
    c = np.zeros((N, 4), dtype=bool)
    for k in range(N):
        first = (k // 5) % 2 == 0
        c[k] = [first, not first, not first, first]
    return c


def line_contacts(pair: tuple[bool, bool, bool, bool]) -> np.ndarray:
    """Alternating line supports: ``pair`` for 5 steps, its complement for 5 (pace: one side;
    bound: one end)."""
    first = np.array(pair)
    return np.array([first if (k // 5) % 2 == 0 else ~first for k in range(N)])


def hand_built_problems() -> dict[str, MpcProblem]:
    a = np.deg2rad(20.0)
    slope_normal = np.array([-np.sin(a), 0.0, np.cos(a)])
    x0_fast = standing_problem().x0.copy()
    x0_fast[[3, 9]] = [1.0, 2.0]
    return {
        "standing_flat": standing_problem(),
        "trot_on_20deg_slope": standing_problem(
            x_ref=walking_reference(np.array([0.5, 0.1])),
            contact=trot_contacts(),
            plane_normal=slope_normal,
            slope=(-a, 0.0),
        ),
        "hazard_ahead": standing_problem(
            x_ref=walking_reference(np.array([1.5, 0.0])),
            hazard=(np.array([1.0, 0.0]), np.array([0.4, 0.0])),
        ),
        "pitch_bound_active": standing_problem(
            x_ref=np.tile(np.r_[0.0, 0.6, 0.0, 0.0, 0.0, HEIGHT, np.zeros(6)], (N, 1)),
            slope=(0.05, 0.0),
        ),
        "past_the_boundary_relaxed": standing_problem(
            x0=x0_fast,
            x_ref=walking_reference(np.array([1.0, 0.0])) + np.r_[np.zeros(3), 1.0, np.zeros(8)],
            hazard=(np.array([1.0, 0.0]), np.array([0.5, 0.0])),
        ),
        "pace_on_slope_roll_rows_released": standing_problem(
            x_ref=walking_reference(np.array([0.3, 0.0])),
            contact=line_contacts((True, False, True, False)),
            plane_normal=slope_normal,
            slope=(-a, 0.05),
        ),
        "bound_on_slope_pitch_rows_released": standing_problem(
            x_ref=walking_reference(np.array([0.3, 0.0])),
            contact=line_contacts((True, True, False, False)),
            plane_normal=slope_normal,
            slope=(-a, 0.05),
        ),
        "three_legs": standing_problem(
            contact=np.tile([True, True, False, True], (N, 1)),
            x_ref=walking_reference(np.array([0.0, 0.3])),
        ),
    }


@pytest.fixture(scope="module")
def tight_mpc() -> _core.Mpc:
    return _core.Mpc(TIGHT)


def test_qp_data_equals_reference_matrices(tight_mpc: _core.Mpc) -> None:
    params = MpcParams.of(tight_mpc)
    problem = random_problem(np.random.default_rng(11), params)
    solve_rust(tight_mpc, problem)
    data = tight_mpc.qp_data()
    ref = build_qp(params, problem)

    def dense(parts: dict) -> np.ndarray:
        m = sp.csc_matrix((parts["data"], parts["indices"], parts["indptr"]), shape=parts["shape"])
        return m.toarray()

    P = dense(data["P"])
    assert np.allclose(P, np.triu(P)), "P must be upper triangular"
    assert np.abs(P + P.T - np.diag(np.diag(P)) - ref.P.toarray()).max() < 1e-12
    assert data["zero_cone"] == ref.A_eq.shape[0]
    assert data["nonneg_cone"] == ref.G.shape[0]
    assert np.abs(dense(data["A"]) - ref.A.toarray()).max() < 1e-12
    assert np.abs(data["b"] - ref.b).max() < 1e-12
    assert np.abs(data["q"] - ref.q).max() < 1e-9


def test_local_rows_of_an_axis_a_line_support_cannot_hold_are_inactive(tight_mpc) -> None:
    params = MpcParams.of(tight_mpc)
    problems = hand_built_problems()
    for name, released in (
        ("pace_on_slope_roll_rows_released", (2, 3)),
        ("bound_on_slope_pitch_rows_released", (0, 1)),
    ):
        problem = problems[name]
        solve_rust(tight_mpc, problem)
        data = tight_mpc.qp_data()
        ref = build_qp(params, problem)
        assert np.abs(data["b"] - ref.b).max() < 1e-12, name
        # Local rows follow the friction (24 per step) and global (1 per step) rows.
        first_local = data["zero_cone"] + 24 * N + N
        b_local = np.asarray(data["b"])[first_local : first_local + 4 * N].reshape(N, 4)
        kept = [r for r in range(4) if r not in released]
        assert np.all(b_local[:, list(released)] == 1.0), name
        assert np.all(b_local[:, kept] != 1.0), name


def test_forces_match_clarabel_reference_on_seeded_random_instances(tight_mpc) -> None:
    params = MpcParams.of(tight_mpc)
    rng = np.random.default_rng(2024)
    diffs = []
    for _ in range(30):
        problem = random_problem(rng, params)
        out = solve_rust(tight_mpc, problem)
        ref = solve_reference(params, problem, "clarabel", **REF_TIGHT)
        if ref is None or not solved(out):
            continue
        diffs.append(rel_diff(out["forces"], ref.forces))
        assert np.abs(out["predicted"] - ref.predicted).max() < 1e-4
    assert len(diffs) >= 28, "both solvers must solve nearly every instance"
    print(f"max relative force difference (clarabel, {len(diffs)} instances): {max(diffs):.2e}")
    assert max(diffs) < 1e-3


def test_forces_match_osqp_reference_where_it_converges(tight_mpc) -> None:
    """OSQP (ADMM) reports "solved" at eps 1e-9 while its polish step can fail; its forces were
    then measured up to 1.4e-3 away from the tight interior-point solution (which the Rust
    forces match to 1e-6), so the bound here is looser than for the clarabel reference."""
    params = MpcParams.of(tight_mpc)
    rng = np.random.default_rng(7)
    diffs = []
    for _ in range(6):
        problem = random_problem(rng, params)
        out = solve_rust(tight_mpc, problem)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ref = solve_reference(params, problem, "osqp")
        if ref is None or not solved(out):
            continue
        diffs.append(rel_diff(out["forces"], ref.forces))
    assert len(diffs) >= 4
    print(f"max relative force difference (osqp, {len(diffs)} instances): {max(diffs):.2e}")
    assert float(np.median(diffs)) < 1e-4
    assert max(diffs) < 5e-3


@pytest.mark.parametrize("name", sorted(hand_built_problems()))
def test_hand_built_instance_matches_reference(tight_mpc, name: str) -> None:
    problem = hand_built_problems()[name]
    params = MpcParams.of(tight_mpc)
    out = solve_rust(tight_mpc, problem)
    ref = solve_reference(params, problem, "clarabel", **REF_TIGHT)
    assert solved(out) and ref is not None
    assert rel_diff(out["forces"], ref.forces) < 1e-3
    assert out["relaxed"] == (name == "past_the_boundary_relaxed")


def test_default_tolerance_matches_reference_net_wrench() -> None:
    """At the default tol 1e-7 the wrench on the body agrees tightly; individual forces differ
    more along the (nearly free) internal-force directions."""
    mpc = _core.Mpc(FULL)
    params = MpcParams.of(mpc)
    rng = np.random.default_rng(99)
    force_diffs, wrench_diffs = [], []
    for _ in range(30):
        problem = random_problem(rng, params)
        out = solve_rust(mpc, problem)
        ref = solve_reference(params, problem, "clarabel", **REF_TIGHT)
        assert solved(out) and ref is not None
        force_diffs.append(rel_diff(out["forces"], ref.forces))
        lev = problem.foot_lever[0]
        w_ref = wrench(ref.forces, lev)
        wrench_diffs.append(
            np.linalg.norm(wrench(out["forces"], lev) - w_ref) / np.linalg.norm(w_ref)
        )
    print(f"default tol: max force diff {max(force_diffs):.2e}, wrench {max(wrench_diffs):.2e}")
    assert max(wrench_diffs) < 2e-3
    assert max(force_diffs) < 1e-2


def test_forces_respect_plane_frame_pyramid_on_tilted_planes(tight_mpc) -> None:
    params = MpcParams.of(tight_mpc)
    rng = np.random.default_rng(5)
    for _ in range(10):
        problem = random_problem(rng, params)
        out = solve_rust(tight_mpc, problem)
        fp = out["forces"] @ plane_rotation(problem.plane_normal)  # rows: R^T f
        tol = 1e-6 * params.f_max
        assert np.all(np.abs(fp[:, :2]) <= params.mu * fp[:, 2:3] + tol)
        assert np.all(fp[:, 2] <= params.f_max + tol)
        swing = ~problem.contact[0]
        assert np.all(np.abs(out["forces"][swing]) < 1e-7)


def test_bad_inputs_raise_errors_naming_the_field() -> None:
    mpc = _core.Mpc()
    kwargs = standing_problem().solve_kwargs()
    bad = dict(kwargs, x_ref=kwargs["x_ref"].copy())
    bad["x_ref"][3, 5] = np.nan
    with pytest.raises(ValueError, match=r"mpc\.x_ref\[3\]\[5\]"):
        mpc.solve(**bad)
    with pytest.raises(ValueError, match=r"foot_lever: got shape \[9, 4, 3\]"):
        mpc.solve(**dict(kwargs, foot_lever=kwargs["foot_lever"][:9]))
    with pytest.raises(ValueError, match=r"mpc\.hazard\.direction_xy"):
        mpc.solve(**dict(kwargs, hazard=([1.0, 1.0], [0.0, 0.0])))
    with pytest.raises(ValueError, match=r"plane\.normal"):
        mpc.solve(**dict(kwargs, plane_normal=[1.0, 0.0, 0.0]))
    with pytest.raises(ValueError, match=r"mpc\.f_min"):
        _core.Mpc({"mpc": {"f_min": 200.0}})


def test_config_reports_constructor_values() -> None:
    mpc = _core.Mpc({"mpc": {"horizon": 6, "mu": 0.7}, "safety": {"global_cbf": False}})
    c = mpc.config()
    assert (c["mpc"]["horizon"], c["mpc"]["mu"], c["safety"]["global_cbf"]) == (6, 0.7, False)
    assert mpc.inertia.shape == (3, 3) and len(c["mpc"]["q_weights"]) == 12
    assert MpcParams.of(mpc).horizon == 6


@pytest.mark.parametrize("formulation", ["sparse", "condensed"])
def test_reduced_formulations_match_the_full_one_and_fill_the_force_plan(formulation: str) -> None:
    full = _core.Mpc(TIGHT)
    reduced = _core.Mpc({"mpc": {**TIGHT["mpc"], "formulation": formulation}})
    assert reduced.config()["mpc"]["formulation"] == formulation
    params = MpcParams.of(full)
    rng = np.random.default_rng(31)
    for _ in range(8):
        problem = random_problem(rng, params)
        a, b = solve_rust(full, problem), solve_rust(reduced, problem)
        assert solved(a) and solved(b)
        # Measured with the robot model's composite mass and inertia (the default model): whole
        # plan up to 1.7e-3 sparse, 8.7e-6 condensed; u_0 up to 4.0e-4 sparse, 2.7e-7 condensed
        # (3.6e-4 and < 1e-4 with the former 12.743 kg model).
        assert rel_diff(b["force_plan"], a["force_plan"]) < 4e-3
        assert rel_diff(b["forces"], a["forces"]) < 1e-3
        assert np.all(b["force_plan"][~problem.contact] == 0.0)
        assert np.array_equal(b["force_plan"][0], b["forces"])


def test_without_qpsolvers_solving_names_the_reference_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "qpsolvers", None)  # import qpsolvers -> ImportError
    params = MpcParams.of(_core.Mpc(TIGHT))
    problem = random_problem(np.random.default_rng(3), params)
    build_qp(params, problem)  # building the QP needs NumPy and SciPy alone
    named = r"qpsolvers.*'reference' extra.*proprio_safe\[reference\]"
    with pytest.raises(ImportError, match=named):
        solve_reference(params, problem, "clarabel")


def test_a_missing_backend_names_it_and_the_reference_extra(monkeypatch) -> None:
    import qpsolvers

    monkeypatch.setattr(qpsolvers, "available_solvers", ["clarabel"])
    params = MpcParams.of(_core.Mpc(TIGHT))
    problem = random_problem(np.random.default_rng(3), params)
    with pytest.raises(ImportError, match=r"backend 'osqp' is not installed.*'reference' extra"):
        solve_reference(params, problem, "osqp")
    with pytest.raises(ValueError, match=r"solver 'cvxopt'"):
        solve_reference(params, problem, "cvxopt")


def test_importing_the_reference_does_not_import_its_solvers() -> None:
    code = ("import sys, proprio_safe.mpc_reference; "
            "print(sorted(m for m in ('qpsolvers', 'osqp', 'clarabel') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
