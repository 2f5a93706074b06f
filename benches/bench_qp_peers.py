"""Benchmark: the Rust MPC's QP against peer QP solvers, each timed by its own solve clock.

For every seeded instance (trot, walk and pace supports, each with the global and local CBF rows
given and without them) the Rust MPC (``_core.Mpc.solve``, clarabel, tol 1e-7) solves it and
reports its solve clock (``solve_time_s``: in-place QP update + solve; the solver's one-time
setup is not in it); ``rust sparse`` is the same on the reduced formulation
(``formulation="sparse"``, every pattern's solver built in an untimed first pass), its u_0
checked against the same reference. The full QP (``qp_data()``) is converted once
(:func:`convert_qp`) to ``1/2 z'Pz + q'z`` s.t. ``A_eq z = b_eq``, ``G z <= h``,
``lb <= z <= ub`` (inequality rows with a single coefficient become variable bounds, empty rows
are dropped: the same problem) and every peer solves it cold (new problem, no warm start).
Every peer also solves the reduced QP of the same instance (the sparse formulation's
``qp_data()``: no force variables for legs in swing; rows ``<peer> (reduced)``, checked against
its own tol-1e-9 clarabel reference and the ``rust sparse`` u_0), so ``rust sparse`` is compared
with the peers on its own QP as well as on the full one. ``--baseline NAME=PYTHONPATH``
(repeatable) adds another build's core (e.g. the d103821 checkout, ``benches/common/baseline.py``)
solving the same instances on today's parameters, on its own solve clock, its u_0 checked against
``rust`` (full).
Peers and the clock each reports:

- ``daqp`` (direct call; dense): DAQP's ``info["solve_time"]`` (its own setup is separate);
- ``piqp`` (qpsolvers, sparse) / ``piqp-dense``: PIQP's ``info.solve_time`` (``compute_timings``);
- ``proxqp`` (qpsolvers, dense backend) / ``proxqp-sparse``: ProxQP's ``info.solve_time`` (us);
- ``highs`` (qpsolvers): wall clock around ``Highs.run`` (qpsolvers does not expose the instance);
- ``clarabel`` (qpsolvers): clarabel's ``solve_time`` (the Rust core's solver, from Python);
- ``hpipm``, ``qpoases`` (casadi ``conic``): casadi's ``stats()["t_wall_solver"]``; HPIPM gets no
  OCP structure from this generic conversion, so it runs as a single dense stage.

Tolerances, set comparably: clarabel 1e-7 (gap abs/rel, feasibility, as the Rust core), PIQP and
ProxQP eps_abs = eps_rel = 1e-7, HPIPM res_g/b/d/m_max 1e-7; the active-set solvers (DAQP,
HiGHS, qpOASES) at their defaults (DAQP primal 1e-6 / dual 1e-12; HiGHS feasibility 1e-7).

Agreement: the Rust core does not export its objective, so each instance's QP is also solved by
clarabel at tol 1e-9 (untimed reference); the reference's u_0 must match the Rust forces (else
the instance is flagged for Rust), and a peer agrees when its objective is within
``OBJ_RTOL * max(1, |obj_ref|)`` of the reference's and its u_0 within ``FORCE_ATOL`` N of the
Rust forces. A solver with any failed or disagreeing instance is flagged and left out of the
fastest-peer comparison (one per QP: full and reduced). Prints a table and writes JSON (default
target/bench/bench_qp_peers.json).

Usage: python benches/bench_qp_peers.py [--instances N] [--seed S] [--solvers a,b,...]
       [--json PATH] [--baseline NAME=PYTHONPATH]
"""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import dataclasses
import os
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Optional

import numpy as np
import qpsolvers
import scipy.sparse as sp

from proprio_safe import _core
from proprio_safe.jsonio import write_json
from proprio_safe.mpc_reference import MpcParams, MpcProblem, random_problem, receding_problem

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common.baseline import baseline_mpc, load_baseline, parse_baseline  # noqa: E402

TOL = 1e-7
"""Solver tolerance shared by the peers that take one (the Rust core's clarabel tol)."""
OBJ_RTOL = 1e-5
"""Objective agreement with the tight reference, relative to max(1, |objective|)."""
FORCE_ATOL = 0.5
"""Agreement of u_0 with the Rust forces, N (max over the 12 components). Loose on purpose: the
force weight r_weight = 1e-5 makes the optimal forces weakly determined, so an objective within
1e-8 can still move a force component by a few hundredths of a newton."""
REF_SETTINGS = {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9, "max_iter": 200}
"""Clarabel settings of the untimed reference solve."""
INF = 1e30
"""Finite stand-in for an infinite bound (DAQP)."""
GAITS = ("trot", "walk", "pace")


# ---------------------------------------------------------------- instances


def gait_contact(gait: str, horizon: int, phase: int) -> np.ndarray:
    """Stance flags (horizon, 4), legs FR, FL, RR, RL. trot: diagonal pairs, pace: lateral pairs
    (5 steps per half cycle); walk: one leg at a time in swing for 2 of every 8 steps (order FR,
    RL, FL, RR), so three feet are always down."""
    contact = np.ones((horizon, 4), dtype=bool)
    for k in range(horizon):
        first = ((k + phase) // 5) % 2 == 0
        if gait == "trot":
            contact[k] = [first, not first, not first, first]
        elif gait == "pace":
            contact[k] = [first, not first, first, not first]
        elif gait == "walk":
            slot = ((k + phase) % 8) // 2
            contact[k, (0, 3, 1, 2)[slot]] = False
        else:
            raise ValueError(f"gait: got {gait!r}, expected one of {GAITS}")
    return contact


@dataclass(frozen=True)
class Instance:
    """One benchmark instance: its label (gait, CBF rows given or not) and the MPC inputs."""

    gait: str
    cbf: bool
    problem: MpcProblem

    @property
    def label(self) -> str:
        return f"{self.gait}/{'cbf' if self.cbf else 'no-cbf'}"


RECEDING_START = 1000
"""First measured step of the receding sequence; the steps before it build the patterns."""


def make_instances(count: int, seed: int, params: MpcParams,
                   sequence: str = "random") -> list[Instance]:
    """``count`` seeded instances from ``mpc_reference.random_problem`` (plane, state, commands,
    hazard and slope), cycling through the gaits and through CBF rows given / not given; or, for
    ``sequence="receding"``, the steps ``RECEDING_START..`` of ``mpc_reference.receding_problem``
    (a trot re-solved every 16 ms, slope rows), in order."""
    if sequence == "receding":
        return [Instance(gait="trot", cbf=True,
                         problem=receding_problem(RECEDING_START + i, params))
                for i in range(count)]
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        gait = GAITS[i % len(GAITS)]
        cbf = (i // len(GAITS)) % 2 == 0
        base = random_problem(rng, params)
        contact = gait_contact(gait, params.horizon, int(rng.integers(0, 10)))
        problem = dataclasses.replace(
            base,
            contact=contact,
            hazard=base.hazard if cbf else None,
            slope=base.slope if cbf else None,
        )
        out.append(Instance(gait=gait, cbf=cbf, problem=problem))
    return out


# ---------------------------------------------------------------- conversion


def _csc(parts: dict) -> sp.csc_matrix:
    """CSC matrix of exported parts without its explicit zeros; copies (the parts stay intact)."""
    m = sp.csc_matrix(
        (parts["data"], parts["indices"], parts["indptr"]), shape=tuple(parts["shape"]), copy=True
    )
    m.eliminate_zeros()
    return m


@dataclass(frozen=True)
class PeerQp:
    """The QP of one Rust solve in general form: minimise 1/2 z'Pz + q'z s.t. A_eq z = b_eq,
    G z <= h, lb <= z <= ub (P full symmetric, matrices CSC, infinite bounds as +-inf)."""

    P: sp.csc_matrix
    q: np.ndarray
    A_eq: sp.csc_matrix
    b_eq: np.ndarray
    G: sp.csc_matrix
    h: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    force_index: Optional[np.ndarray]
    """Indices of u_0 (FR, FL, RR, RL, each x y z) in z, or None for a layout not known here."""

    @property
    def n(self) -> int:
        return self.q.size

    def objective(self, z: np.ndarray) -> float:
        return float(0.5 * z @ (self.P @ z) + self.q @ z)

    def forces(self, z: np.ndarray) -> Optional[np.ndarray]:
        """u_0 of solution z as (4, 3) world N, or None when the layout is unknown."""
        if self.force_index is None:
            return None
        f = np.where(self.force_index >= 0, z[np.maximum(self.force_index, 0)], 0.0)
        return f.reshape(4, 3)


def force_indices(n_var: int, horizon: int, stance0: Optional[np.ndarray] = None
                  ) -> Optional[np.ndarray]:
    """Where u_0 sits in z for the QP layouts of the Rust core known to this benchmark: the full
    QP (``stance0`` None), or the reduced QP of the sparse formulation, whose u_0 holds only the
    legs in stance at step 0 (``stance0``, (4,) bool): their indices, and -1 for a leg in swing
    (its force is 0)."""
    if stance0 is None:
        if n_var == 29 * horizon:  # full layout [x_1..x_N, u_0..u_{N-1}, 5 slacks per step]
            return np.arange(12 * horizon, 12 * horizon + 12)
        return None
    # reduced layout [x_1..x_N, u_0 of the stance legs, ...]
    out = np.full(12, -1)
    start = 12 * horizon
    for leg in np.flatnonzero(stance0):
        out[3 * leg : 3 * leg + 3] = np.arange(start, start + 3)
        start += 3
    return out


def convert_qp(qp: dict, horizon: int, stance0: Optional[np.ndarray] = None) -> PeerQp:
    """Converts ``_core.Mpc.qp_data()`` (P upper triangular, A z + s = b with s in the zero cone
    for the first ``zero_cone`` rows and in the non-negative cone for the rest) to a
    :class:`PeerQp`. Inequality rows with one coefficient become bounds (the tightest per
    variable); empty rows are dropped. ``stance0``: the step-0 stance legs of a reduced QP
    (sparse formulation; None for the full QP). Raises ValueError for an empty row that is
    infeasible."""
    P_upper = _csc(qp["P"])
    P = (P_upper + P_upper.T - sp.diags(P_upper.diagonal())).tocsc()
    q = np.asarray(qp["q"], dtype=float)
    A = _csc(qp["A"]).tocsr()
    b = np.asarray(qp["b"], dtype=float)
    n_eq, n_ineq = int(qp["zero_cone"]), int(qp["nonneg_cone"])
    if A.shape != (n_eq + n_ineq, q.size) or b.size != A.shape[0]:
        raise ValueError(
            f"qp_data: A {A.shape}, b {b.size}, q {q.size} do not fit the cones "
            f"({n_eq} zero + {n_ineq} non-negative rows)"
        )
    nnz = np.diff(A.indptr)
    empty = nnz == 0
    bad_eq = empty[:n_eq] & (np.abs(b[:n_eq]) > 1e-12)
    bad_ineq = empty[n_eq:] & (b[n_eq:] < 0)
    if bad_eq.any() or bad_ineq.any():
        rows = np.flatnonzero(np.concatenate([bad_eq, bad_ineq]))
        raise ValueError(f"qp_data: empty rows {rows.tolist()} with infeasible bounds")
    eq_rows = np.flatnonzero(~empty[:n_eq])
    ineq = np.arange(n_eq, n_eq + n_ineq)
    single = ineq[nnz[ineq] == 1]
    general = ineq[nnz[ineq] > 1]
    lb = np.full(q.size, -np.inf)
    ub = np.full(q.size, np.inf)
    for r in single:
        j, a = A.indices[A.indptr[r]], A.data[A.indptr[r]]
        if a > 0:
            ub[j] = min(ub[j], b[r] / a)
        else:
            lb[j] = max(lb[j], b[r] / a)
    return PeerQp(
        P=P,
        q=q,
        A_eq=A[eq_rows].tocsc(),
        b_eq=b[eq_rows],
        G=A[general].tocsc(),
        h=b[general],
        lb=lb,
        ub=ub,
        force_index=force_indices(q.size, horizon, stance0),
    )


# ---------------------------------------------------------------- peers


@dataclass
class PeerResult:
    """z (None if the solver failed), the solver's own solve time and its setup + solve time, s
    (None where it reports no separate setup)."""

    z: Optional[np.ndarray]
    solve_s: float
    total_s: Optional[float] = None


def _qpsolvers_solution(qp: PeerQp, solver: str, dense: bool = False, **opts: Any) -> Any:
    """qpsolvers' solve of ``qp`` with CSC matrices, or dense arrays for a dense backend."""
    mats = [m.toarray() if dense else m for m in (qp.P, qp.G, qp.A_eq)]
    problem = qpsolvers.Problem(mats[0], qp.q, mats[1], qp.h, mats[2], qp.b_eq, qp.lb, qp.ub)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return qpsolvers.solve_problem(problem, solver=solver, **opts)


def _found(sol: Any) -> Optional[np.ndarray]:
    ok = sol.found and sol.x is not None and np.all(np.isfinite(sol.x))
    return np.asarray(sol.x) if ok else None


def solve_daqp(qp: PeerQp) -> PeerResult:
    import daqp

    # Bounds first (DAQP's simple bounds cover the first n constraints), then G, then A_eq.
    A = np.vstack([qp.G.toarray(), qp.A_eq.toarray()])
    upper = np.concatenate([np.minimum(qp.ub, INF), qp.h, qp.b_eq])
    lower = np.concatenate([np.maximum(qp.lb, -INF), np.full(qp.h.size, -INF), qp.b_eq])
    sense = np.zeros(upper.size, dtype=ctypes.c_int)
    sense[qp.n + qp.h.size :] = 5  # equality (active, immutable)
    x, _, flag, info = daqp.solve(qp.P.toarray(), qp.q, A, upper, lower, sense)
    z = np.asarray(x) if flag > 0 else None
    return PeerResult(z, info["solve_time"], info["solve_time"] + info["setup_time"])


def _solve_piqp(qp: PeerQp, backend: str) -> PeerResult:
    sol = _qpsolvers_solution(
        qp,
        "piqp",
        backend == "dense",
        backend=backend,
        eps_abs=TOL,
        eps_rel=TOL,
        compute_timings=True,
    )
    info = sol.extras["info"]
    return PeerResult(_found(sol), info.solve_time, info.run_time)


def _solve_proxqp(qp: PeerQp, backend: str) -> PeerResult:
    sol = _qpsolvers_solution(
        qp,
        "proxqp",
        backend == "dense",
        backend=backend,
        eps_abs=TOL,
        eps_rel=TOL,
        compute_timings=True,
    )
    info = sol.extras["info"]
    return PeerResult(_found(sol), info.solve_time * 1e-6, info.run_time * 1e-6)  # us -> s


HIGHS_TIME_LIMIT_S = 10.0
"""HiGHS's own time limit per solve, s: a solve that hits it counts as failed (a 60-instance run
on the loaded 2-core machine once sat in HiGHS for over 40 minutes)."""


def solve_highs(qp: PeerQp) -> PeerResult:
    sol = _qpsolvers_solution(qp, "highs", time_limit=HIGHS_TIME_LIMIT_S)
    return PeerResult(_found(sol), sol.solve_time)


def solve_clarabel(qp: PeerQp) -> PeerResult:
    sol = _qpsolvers_solution(qp, "clarabel", tol_gap_abs=TOL, tol_gap_rel=TOL, tol_feas=TOL)
    return PeerResult(_found(sol), sol.extras["solve_time"])


CASADI_OPTIONS: dict[str, dict] = {
    "hpipm": {
        "error_on_fail": False,
        "hpipm": {
            "warm_start": 0,
            "res_g_max": TOL,
            "res_b_max": TOL,
            "res_d_max": TOL,
            "res_m_max": TOL,
            "iter_max": 100,
        },
    },
    "qpoases": {"error_on_fail": False, "printLevel": "none", "sparse": True},
}


def _casadi_sparse(m: sp.csc_matrix) -> Any:
    import casadi as ca

    m = m.tocsc()
    m.sort_indices()
    pattern = ca.Sparsity(m.shape[0], m.shape[1], m.indptr.tolist(), m.indices.tolist())
    return ca.DM(pattern, m.data.tolist())


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Sends the process's C-level stdout to /dev/null (qpOASES prints a banner per instance)."""
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def casadi_solver(plugin: str) -> Callable[[PeerQp], PeerResult]:
    """A casadi ``conic`` peer; H = P, A = [A_eq; G] with lba = [b_eq; -inf], uba = [b_eq; h]."""

    def solve(qp: PeerQp) -> PeerResult:
        import casadi as ca

        H = _casadi_sparse(qp.P)
        A = _casadi_sparse(sp.vstack([qp.A_eq, qp.G], format="csc"))
        opts = dict(CASADI_OPTIONS[plugin])
        if plugin == "hpipm":  # one dense stage: casadi's structure detection fails on this QP
            opts.update({"N": 0, "nx": [qp.n], "nu": [0], "ng": [A.size1()]})
        lba = np.concatenate([qp.b_eq, np.full(qp.h.size, -np.inf)])
        uba = np.concatenate([qp.b_eq, qp.h])
        with _quiet_stdout():
            solver = ca.conic("peer", plugin, {"h": H.sparsity(), "a": A.sparsity()}, opts)
            r = solver(h=H, g=qp.q, a=A, lba=lba, uba=uba, lbx=qp.lb, ubx=qp.ub)
        stats = solver.stats()
        z = np.asarray(r["x"]).ravel()
        ok = stats.get("success", False) and np.all(np.isfinite(z))
        return PeerResult(z if ok else None, stats["t_wall_solver"])

    return solve


@dataclass(frozen=True)
class Peer:
    name: str
    clock: str
    solve: Callable[[PeerQp], PeerResult]
    module: str
    """Module that must import for the peer to be available."""


PEERS = {
    p.name: p
    for p in [
        Peer("daqp", "DAQP info solve_time", solve_daqp, "daqp"),
        Peer("piqp", "PIQP info.solve_time", lambda qp: _solve_piqp(qp, "sparse"), "piqp"),
        Peer("piqp-dense", "PIQP info.solve_time", lambda qp: _solve_piqp(qp, "dense"), "piqp"),
        Peer(
            "proxqp", "ProxQP info.solve_time", lambda qp: _solve_proxqp(qp, "dense"), "proxsuite"
        ),
        Peer(
            "proxqp-sparse",
            "ProxQP info.solve_time",
            lambda qp: _solve_proxqp(qp, "sparse"),
            "proxsuite",
        ),
        Peer("highs", "wall: Highs.run", solve_highs, "highspy"),
        Peer("clarabel", "clarabel solve_time", solve_clarabel, "clarabel"),
        Peer("hpipm", "casadi t_wall_solver", casadi_solver("hpipm"), "casadi"),
        Peer("qpoases", "casadi t_wall_solver", casadi_solver("qpoases"), "casadi"),
    ]
}


def availability(peer: Peer) -> Optional[str]:
    """None if the peer can run here, else the reason it cannot."""
    try:
        __import__(peer.module)
    except ImportError as e:
        return f"not installed ({e})"
    if peer.module == "casadi":
        import casadi as ca

        if not ca.has_conic(peer.name):
            return f"casadi conic plugin '{peer.name}' does not load"
    return None


# ---------------------------------------------------------------- benchmark


def reference_solution(qp: PeerQp) -> Optional[np.ndarray]:
    """Untimed tight clarabel solve of ``qp`` (the agreement reference)."""
    return _found(_qpsolvers_solution(qp, "clarabel", **REF_SETTINGS))


def check(qp: PeerQp, z: np.ndarray, obj_ref: float, rust_forces: np.ndarray) -> dict:
    """Objective error to the reference (relative), u_0 error to the Rust forces (N) and the
    largest violation of an equality, inequality or bound (reported, not judged)."""
    obj_err = abs(qp.objective(z) - obj_ref) / max(1.0, abs(obj_ref))
    viol = max(
        float(np.max(np.abs(qp.A_eq @ z - qp.b_eq), initial=0.0)),
        float(np.max(qp.G @ z - qp.h, initial=0.0)),
        float(np.max(qp.lb - z, initial=0.0)),
        float(np.max(z - qp.ub, initial=0.0)),
    )
    f = qp.forces(z)
    force_err = None if f is None else float(np.max(np.abs(f - rust_forces)))
    agrees = obj_err <= OBJ_RTOL and (force_err is None or force_err <= FORCE_ATOL)
    return {"obj_err": obj_err, "force_err": force_err, "violation": viol, "agrees": bool(agrees)}


def stats_ms(samples_s: list[float]) -> dict[str, Optional[float]]:
    if not samples_s:
        return {"median_ms": None, "p90_ms": None}
    a = np.asarray(samples_s) * 1e3
    return {"median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90))}


OK_STATUS = ("Solved", "AlmostSolved")
REDUCED = " (reduced)"
"""Suffix of a peer's row on the reduced QP (the sparse formulation's, of the same instance)."""


def solve_peer(p: Peer, qp: PeerQp, obj_ref: Optional[float], forces: np.ndarray) -> dict:
    """One peer solve of ``qp``, checked against the reference objective ``obj_ref`` (None: the
    Rust solve of this QP was not confirmed, so the peer is not judged) and the Rust u_0."""
    try:
        res = p.solve(qp)
    except Exception as e:  # a peer's crash is its failure, not the benchmark's
        return {"status": "failed", "error": repr(e)}
    entry: dict[str, Any] = {"solve_s": res.solve_s, "total_s": res.total_s}
    if res.z is None:
        entry["status"] = "failed"
    elif obj_ref is None:
        entry["status"] = "unchecked"
    else:
        entry.update(check(qp, res.z, obj_ref, forces))
        entry["status"] = "agrees" if entry["agrees"] else "disagrees"
    return entry


def _rust_entry(out: dict, f_ref: Optional[np.ndarray]) -> dict:
    """A Rust solve's clock, status and u_0 error to the reference forces ``f_ref`` (N)."""
    f_err = None if f_ref is None else float(np.max(np.abs(np.asarray(out["forces"]) - f_ref)))
    return {"solve_s": out["solve_time_s"], "status": str(out["status"]),
            "iterations": out["iterations"], "force_err": f_err,
            "agrees": str(out["status"]) in OK_STATUS and f_err is not None
            and f_err <= FORCE_ATOL}


def _rust_row(clock: str, entries: list[dict], rust_t: np.ndarray) -> dict:
    errs = [e["force_err"] for e in entries if e.get("force_err") is not None]
    ok = [e for e in entries if "solve_s" in e]
    return {
        "clock": clock,
        **stats_ms([e["solve_s"] for e in ok]),
        "ratio_to_rust": float(np.median([e["solve_s"] / rt for e, rt in zip(entries, rust_t)
                                          if "solve_s" in e])) if ok else None,
        "agree": sum(e["agrees"] for e in entries),
        "disagree": sum(not e["agrees"] and e["status"] in OK_STATUS for e in entries),
        "failed": sum(e["status"] not in OK_STATUS for e in entries),
        "max_force_err_N": max(errs) if errs else None,
        "mean_iterations": float(np.mean([e["iterations"] for e in ok])) if ok else None,
    }


def _peer_row(p: Peer, entries: list[dict], base_t: np.ndarray) -> dict:
    solved = [(e, rt) for e, rt in zip(entries, base_t) if e["status"] != "failed"]
    total = [e["total_s"] for e, _ in solved if e.get("total_s") is not None]
    ratios = [e["solve_s"] / rt for e, rt in solved]
    obj_errs = [e["obj_err"] for e in entries if "obj_err" in e]
    f_errs = [e["force_err"] for e in entries if e.get("force_err") is not None]
    viols = [e["violation"] for e in entries if "violation" in e]
    return {
        "clock": p.clock,
        **stats_ms([e["solve_s"] for e, _ in solved]),
        "setup_plus_solve": stats_ms(total),
        "ratio_to_rust": float(np.median(ratios)) if ratios else None,
        "agree": sum(e["status"] == "agrees" for e in entries),
        "disagree": sum(e["status"] == "disagrees" for e in entries),
        "failed": sum(e["status"] == "failed" for e in entries),
        "max_obj_err": max(obj_errs) if obj_errs else None,
        "max_force_err_N": max(f_errs) if f_errs else None,
        "max_violation": max(viols) if viols else None,
    }


def _fastest(rows: dict[str, dict], names: list[str], n: int) -> Optional[str]:
    """The fastest of ``names`` that agreed on all ``n`` instances and never failed."""
    eligible = {k: rows[k]["median_ms"] for k in names
                if rows[k].get("median_ms") is not None and rows[k]["agree"] == n
                and rows[k]["failed"] == 0}
    return min(eligible, key=eligible.get) if eligible else None


def run(instances: list[Instance], peers: list[Peer], warmup: int = 3,
        baselines: Optional[dict[str, Any]] = None, sequence: str = "random") -> dict:
    """Solves every instance with the Rust core (full and sparse formulations) and the
    ``baselines`` (name -> another build's ``Mpc``), then, interleaved so that load drifts hit
    all alike, each available peer on the exported full QP and on the sparse formulation's
    reduced QP; returns the per-solver rows and the per-instance records."""
    baselines = baselines or {}
    # qp_data(): the full QP; interior point only (d103821's formulation)
    mpc = _core.Mpc({"mpc": {"formulation": "full", "active_set": False}})
    horizon = int(mpc.config()["mpc"]["horizon"])
    for inst in instances[:warmup]:
        mpc.solve(**inst.problem.solve_kwargs())
    # qp_data(): the reduced QP, interior point only
    reduced = _core.Mpc({"mpc": {"formulation": "sparse", "active_set": False}})
    default = _core.Mpc()  # the controller's MPC: sparse, from the predicted active set first
    params = MpcParams.of(default)
    warm = ([receding_problem(s, params) for s in range(0, RECEDING_START, 4)]
            if sequence == "receding" else [])
    for p in warm:
        default.solve(**p.solve_kwargs())
        reduced.solve(**p.solve_kwargs())
    for inst in instances:  # builds every pattern's solver outside the timed pass
        reduced.solve(**inst.problem.solve_kwargs())
        default.solve(**inst.problem.solve_kwargs())
        for b in baselines.values():
            b.solve(**inst.problem.solve_kwargs())
    unavailable = {p.name: availability(p) for p in peers}
    active = [p for p in peers if unavailable[p.name] is None]
    for p in active:  # warm-up: imports, first-call costs
        mpc.solve(**instances[0].problem.solve_kwargs())
        p.solve(convert_qp(mpc.qp_data(), horizon))

    records = []
    for inst in instances:
        kw = inst.problem.solve_kwargs()
        out = mpc.solve(**kw)
        qp = convert_qp(mpc.qp_data(), horizon)
        out_r = reduced.solve(**kw)
        qp_r = convert_qp(reduced.qp_data(), horizon, np.asarray(inst.problem.contact[0]))
        out_d = default.solve(**kw)
        base_out = {}
        for name, b in baselines.items():
            try:
                base_out[name] = b.solve(**kw)
            except (ValueError, TypeError, RuntimeError) as e:  # cannot take the instance
                base_out[name] = {"status": f"error: {e}", "forces": None}
        z_ref = reference_solution(qp)
        z_ref_r = reference_solution(qp_r)
        rec: dict[str, Any] = {"label": inst.label, "peers": {}, "peers_reduced": {}}
        f_ref = None if z_ref is None else qp.forces(z_ref)
        rec["rust"] = _rust_entry(out, f_ref)
        obj_ref = None
        if rec["rust"]["agrees"]:
            obj_ref = qp.objective(z_ref)
            rec["reference"] = check(qp, z_ref, obj_ref, out["forces"])
            rec["rust"]["agrees"] = rec["reference"]["agrees"]
            obj_ref = obj_ref if rec["rust"]["agrees"] else None
        # the sparse formulation: u_0 against the full QP's reference (the same answer), and
        # its own reduced QP's reference confirms that QP for the reduced-QP peers
        rec["rust sparse"] = _rust_entry(out_r, f_ref)
        rec["rust default"] = _rust_entry(out_d, f_ref)
        f_ref_r = None if z_ref_r is None else qp_r.forces(z_ref_r)
        red_ok = f_ref_r is not None and _rust_entry(out_r, f_ref_r)["agrees"]
        obj_ref_r = qp_r.objective(z_ref_r) if red_ok else None
        for name, o in base_out.items():
            if o.get("forces") is None:
                rec[name] = {"status": o["status"], "agrees": False}
            else:
                rec[name] = _rust_entry(o, np.asarray(out["forces"]))
        for p in active:
            rec["peers"][p.name] = solve_peer(p, qp, obj_ref, out["forces"])
            rec["peers_reduced"][p.name] = solve_peer(p, qp_r, obj_ref_r, out_r["forces"])
        records.append(rec)

    n = len(records)
    rust_t = np.array([r["rust"]["solve_s"] for r in records])
    sparse_t = np.array([r["rust sparse"]["solve_s"] for r in records])
    rows: dict[str, dict] = {
        "rust": _rust_row("MpcOutput.solve_time_s (update + solve), formulation full",
                          [r["rust"] for r in records], rust_t),
        "rust sparse": _rust_row("MpcOutput.solve_time_s (update + solve), formulation sparse",
                                 [r["rust sparse"] for r in records], rust_t),
        "rust default": _rust_row("MpcOutput.solve_time_s (update + solve), the controller's "
                                  "MPC: sparse, from the predicted active set first",
                                  [r["rust default"] for r in records], rust_t),
    }
    for name in baselines:
        rows[name] = _rust_row(f"{name} MpcOutput.solve_time_s (update + solve)",
                               [r[name] for r in records], rust_t)
    for p in peers:
        for suffix, key, base_t in (("", "peers", rust_t), (REDUCED, "peers_reduced", sparse_t)):
            if unavailable[p.name] is not None:
                rows[p.name + suffix] = {"clock": p.clock, "not_available": unavailable[p.name]}
            else:
                rows[p.name + suffix] = _peer_row(p, [r[key][p.name] for r in records], base_t)
    full_peers = [p.name for p in active]
    fastest = _fastest(rows, full_peers, n)
    fastest_r = _fastest(rows, [f + REDUCED for f in full_peers], n)
    verdict: dict[str, Any] = {"fastest_peer": fastest, "fastest_peer_reduced": fastest_r}
    rust_med, sparse_med = rows["rust"]["median_ms"], rows["rust sparse"]["median_ms"]
    default_med = rows["rust default"]["median_ms"]
    if fastest is not None:
        verdict["rust_over_fastest"] = rust_med / rows[fastest]["median_ms"]
        verdict["within_1_5x"] = verdict["rust_over_fastest"] <= 1.5
        verdict["rust_sparse_over_fastest"] = sparse_med / rows[fastest]["median_ms"]
        verdict["rust_sparse_within_1_5x"] = verdict["rust_sparse_over_fastest"] <= 1.5
        verdict["rust_default_over_fastest"] = default_med / rows[fastest]["median_ms"]
        verdict["rust_default_within_1_5x"] = verdict["rust_default_over_fastest"] <= 1.5
    if fastest_r is not None:
        verdict["rust_sparse_over_fastest_reduced"] = sparse_med / rows[fastest_r]["median_ms"]
        verdict["rust_sparse_within_1_5x_reduced"] = (
            verdict["rust_sparse_over_fastest_reduced"] <= 1.5)
        verdict["rust_default_over_fastest_reduced"] = default_med / rows[fastest_r]["median_ms"]
        verdict["rust_default_within_1_5x_reduced"] = (
            verdict["rust_default_over_fastest_reduced"] <= 1.5)
    verdict["baselines"] = {
        name: {"rust_over_baseline": rust_med / rows[name]["median_ms"],
               "rust_sparse_over_baseline": sparse_med / rows[name]["median_ms"],
               "baseline_agree": rows[name]["agree"]}
        for name in baselines if rows[name].get("median_ms")}
    by_label: dict[str, dict[str, Optional[float]]] = {}
    for label in dict.fromkeys(r["label"] for r in records):
        recs = [r for r in records if r["label"] == label]
        cell = {
            name: stats_ms([r[name]["solve_s"] for r in recs if "solve_s" in r[name]])["median_ms"]
            for name in ("rust", "rust sparse", "rust default", *baselines)
        }
        for p in active:
            for suffix, key in (("", "peers"), (REDUCED, "peers_reduced")):
                ok = [r[key][p.name]["solve_s"] for r in recs
                      if r[key][p.name]["status"] != "failed"]
                cell[p.name + suffix] = stats_ms(ok)["median_ms"]
        by_label[label] = cell
    return {"rows": rows, "fastest": verdict, "median_ms_by_class": by_label, "records": records}


def print_table(result: dict, n_instances: int, seed: int) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"MPC QP vs peer solvers: {n_instances} instances (seed {seed}), cold solves, "
        f"times in ms by each solver's own clock"
    )
    for col in (
        "solver",
        "clock",
        "median",
        "p90",
        "setup+solve med",
        "x rust same QP",
        "agreement",
        "failed",
        "max obj err",
        "max |df| N",
        "max viol",
    ):
        table.add_column(
            col, justify="left" if col in ("solver", "clock", "agreement") else "right"
        )

    def num(v: Optional[float], fmt: str) -> str:
        return "-" if v is None else format(v, fmt)

    for name, r in result["rows"].items():
        if "not_available" in r:
            table.add_row(name, r["clock"], f"not available: {r['not_available']}", *[""] * 8)
            continue
        flagged = r["disagree"] > 0 or r["failed"] > 0
        agreement = f"{r['agree']}/{n_instances}" + (" (flagged)" if flagged else "")
        table.add_row(
            name,
            r["clock"],
            num(r["median_ms"], ".3f"),
            num(r["p90_ms"], ".3f"),
            num(r.get("setup_plus_solve", {}).get("median_ms"), ".3f"),
            num(r["ratio_to_rust"], ".2f"),
            agreement + (f", {r['disagree']} disagree" if r["disagree"] else ""),
            str(r["failed"]),
            num(r.get("max_obj_err"), ".1e"),
            num(r.get("max_force_err_N"), ".1e"),
            num(r.get("max_violation"), ".1e"),
        )
    console = Console(width=170)
    console.print(table)
    by_class = result["median_ms_by_class"]
    solvers = list(next(iter(by_class.values())))
    classes = Table(title="median solve time by instance class, ms (failed solves left out)")
    classes.add_column("class")
    for name in solvers:
        classes.add_column(name, justify="right")
    for label, cell in by_class.items():
        classes.add_row(label, *[num(cell[name], ".2f") for name in solvers])
    console.print(classes)
    v = result["fastest"]

    def within(ratio: float) -> str:
        return f"{ratio:.2f} -> {'within' if ratio <= 1.5 else 'NOT within'} 1.5x"

    if v["fastest_peer"] is None:
        console.print("full QP: no peer agreed on every instance: no fastest-peer comparison")
    else:
        console.print(
            f"full QP: fastest agreeing peer {v['fastest_peer']}; rust (full) median / its "
            f"median = {within(v['rust_over_fastest'])}; rust sparse / it = "
            f"{within(v['rust_sparse_over_fastest'])}; rust default (active set) / it = "
            f"{within(v['rust_default_over_fastest'])}")
    if v["fastest_peer_reduced"] is None:
        console.print("reduced QP: no peer agreed on every instance: no fastest-peer comparison")
    else:
        console.print(
            f"reduced QP: fastest agreeing peer {v['fastest_peer_reduced']}; rust sparse median "
            f"/ its median = {within(v['rust_sparse_over_fastest_reduced'])}; rust default "
            f"(active set) / it = {within(v['rust_default_over_fastest_reduced'])}")
    for name, b in v["baselines"].items():
        console.print(
            f"baseline {name} (agrees with rust full on {b['baseline_agree']}/{n_instances}): "
            f"rust full / {name} = {b['rust_over_baseline']:.3f}, rust sparse / {name} = "
            f"{b['rust_sparse_over_baseline']:.3f} (issue 9: <= 0.333)")
    console.print(
        f"agreement: objective within {OBJ_RTOL:g} x max(1, |obj|) of a clarabel tol-1e-9 "
        f"reference, u_0 within {FORCE_ATOL:g} N of the Rust forces"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--instances", type=int, default=60)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--sequence", choices=("random", "receding"), default="random",
                        help="random: unrelated seeded instances (default); receding: the "
                        "receding-horizon sequence of a trot re-solved every 16 ms, in order "
                        "(the peers still solve each instance cold, on their own clocks)")
    parser.add_argument(
        "--solvers",
        type=str,
        default=",".join(PEERS),
        help=f"comma-separated peers among {', '.join(PEERS)}",
    )
    parser.add_argument("--json", type=Path, default=Path("target/bench/bench_qp_peers.json"))
    parser.add_argument("--baseline", type=parse_baseline, action="append", default=[],
                        metavar="NAME=PYTHONPATH",
                        help="another build's core (e.g. the d103821 checkout) solving the "
                        "same instances, on its own solve clock")
    args = parser.parse_args()
    names = [s.strip() for s in args.solvers.split(",") if s.strip()]
    unknown = [s for s in names if s not in PEERS]
    if unknown:
        parser.error(f"--solvers: unknown {unknown}, expected some of {list(PEERS)}")
    if args.instances < 1:
        parser.error(f"--instances: got {args.instances}, expected >= 1")

    params = MpcParams.of(_core.Mpc())
    instances = make_instances(args.instances, args.seed, params, args.sequence)
    solver_cfg = _core.Mpc().config()["mpc"]
    baselines = {}
    for name, so in args.baseline:
        baselines[name], not_taken = baseline_mpc(
            load_baseline(name, so).core, params,
            {"tol": solver_cfg["tol"], "max_iter": solver_cfg["max_iter"]})
        if not_taken:
            print(f"baseline {name} did not take: {', '.join(not_taken)}")
    t0 = time.perf_counter()
    result = run(instances, [PEERS[s] for s in names], baselines=baselines,
                 sequence=args.sequence)
    print_table(result, args.instances, args.seed)
    print(f"benchmark wall time {time.perf_counter() - t0:.1f} s")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "benchmark": "bench_qp_peers",
        "instances": args.instances,
        "seed": args.seed,
        "sequence": args.sequence,
        "tolerances": {"solver_tol": TOL, "obj_rtol": OBJ_RTOL, "force_atol_N": FORCE_ATOL},
        **result,
    }
    write_json(args.json, payload, non_finite="null")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
