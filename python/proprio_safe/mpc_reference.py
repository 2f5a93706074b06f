"""Independent NumPy/SciPy reference of the CBF-MPC quadratic program (paper Sec. IV, eq. MPC).

It builds the same QP as the Rust core (``proprio_safe._core.Mpc``) from the same inputs, written
separately from the Rust code, and solves it through :mod:`qpsolvers` with the ``clarabel`` or
``osqp`` backend. It exists to check the Rust matrices and forces and to compare speed; it is not
meant for control. The solvers are the ``reference`` extra (``pip install
'proprio_safe[reference]'``, part of ``[test]``), imported only when a QP is solved; building the
QP needs NumPy and SciPy alone.

Problem (cost ``sum_k ||x_k - x_ref_k||^2_Q + ||u_k||^2_R + slack penalties``)::

    minimise 1/2 z'Pz + q'z   subject to   A_eq z = b_eq,   G z <= h

Variable order ``z = [x_1..x_N, u_0..u_{N-1}, slacks]`` with state ``x = [rpy, p_com, omega,
v_com]`` (rad, m, rad/s and m/s, world frame except the Euler angles; in the QP, yaw and position
are taken relative to those of ``x0``, which the model is invariant to), forces ``u`` in the world
frame (N, legs FR, FL, RR, RL) and one slack per CBF row per step ``[global, pitch_lower,
pitch_upper, roll_lower, roll_upper]``. Equality rows: the dynamics of each step, then
``delta u = 0`` for every force component (delta = 1 in swing, 0 in stance). Inequality rows:
friction pyramid and normal bounds in the plane frame (6 per leg per step), the global CBF row
of each step, the four local CBF rows of each step, and ``-s <= 0``. Inactive CBF rows are zero
rows with bound 1; the local rows of an axis are inactive at x_k when the support of step k - 1
cannot hold it (roll: no stance foot on one side; pitch: none at one end). The pyramid and
lower-bound rows of a swing foot get bound 1 (its force is pinned to zero by the equality rows).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional, Tuple

import numpy as np
import scipy.sparse as sp

from . import _core
from ._core import GRAVITY


def _flat(mpc: _core.Mpc) -> dict[str, Any]:
    """The QP parameters of a ``_core.Mpc``: the keys of its configuration's ``mpc`` and
    ``safety`` tables (no name is shared between them), ``mass`` and the model's ``inertia``."""
    cfg = mpc.config()
    return {**cfg["safety"], **cfg["mpc"], "mass": cfg["mass"], "inertia": mpc.inertia}


#: The core's MPC defaults (the robot model's composite mass and inertia, the Go1 trot numbers):
#: the reference states none of its own.
_CORE = _flat(_core.Mpc())

LEVER_SIGNS = np.array([[1.0, -1.0], [1.0, 1.0], [-1.0, -1.0], [-1.0, 1.0]])
"""Hip-corner signs (x, y) of the legs FR, FL, RR, RL."""


@dataclass(frozen=True)
class MpcParams:
    """Parameters of the QP; field names and units as the configuration keys of ``_core.Mpc``
    (``mpc`` and ``safety`` tables, ``mass``) and its ``inertia``."""

    horizon: int = int(_CORE["horizon"])
    dt: float = float(_CORE["dt"])
    q_weights: Tuple[float, ...] = tuple(float(v) for v in _CORE["q_weights"])
    r_weight: float = float(_CORE["r_weight"])
    mass: float = float(_CORE["mass"])
    inertia: np.ndarray = field(
        default_factory=lambda: np.array(_CORE["inertia"], dtype=float)
    )
    mu: float = float(_CORE["mu"])
    f_min: float = float(_CORE["f_min"])
    f_max: float = float(_CORE["f_max"])
    gamma: float = float(_CORE["gamma"])
    alpha_global: float = float(_CORE["alpha_global"])
    alpha_local: float = float(_CORE["alpha_local"])
    delta_pitch: float = float(_CORE["delta_pitch"])
    delta_roll: float = float(_CORE["delta_roll"])
    global_cbf: bool = bool(_CORE["global_cbf"])
    local_cbf: bool = bool(_CORE["local_cbf"])
    slack_linear: float = float(_CORE["slack_linear"])
    slack_quadratic: float = float(_CORE["slack_quadratic"])

    @classmethod
    def of(cls, mpc: _core.Mpc) -> MpcParams:
        """The parameters a ``_core.Mpc`` was built with (keys the QP does not use, such as
        ``tol``, are left out)."""
        flat = _flat(mpc)
        kw = {k: flat[k] for k in cls.__dataclass_fields__}
        kw["q_weights"] = tuple(float(v) for v in kw["q_weights"])
        kw["inertia"] = np.asarray(kw["inertia"], dtype=float)
        return cls(**kw)


@dataclass(frozen=True)
class MpcProblem:
    """Inputs of one solve (shapes for horizon N).

    x0 (12,); x_ref (N, 12): references of x_1..x_N; foot_lever (N, 4, 3): foot - COM in the
    world, m; contact (N, 4) bool; plane_normal (3,) and plane_d: plane n.p + d = 0 (any scale);
    hazard: None or (d_xy unit (2,), S'_xy (2,)); slope: None or (pitch, roll) in rad.
    """

    x0: np.ndarray
    x_ref: np.ndarray
    foot_lever: np.ndarray
    contact: np.ndarray
    plane_normal: np.ndarray
    plane_d: float
    hazard: Optional[Tuple[np.ndarray, np.ndarray]] = None
    slope: Optional[Tuple[float, float]] = None

    def solve_kwargs(self) -> dict:
        """Keyword arguments for ``_core.Mpc.solve``."""
        return {
            "x0": self.x0,
            "x_ref": self.x_ref,
            "foot_lever": self.foot_lever,
            "contact": self.contact,
            "plane_normal": self.plane_normal,
            "plane_d": self.plane_d,
            "hazard": self.hazard,
            "slope": self.slope,
        }


@dataclass(frozen=True)
class ReferenceQp:
    """The QP in qpsolvers form plus the stacked clarabel form (A = [A_eq; G], b = [b_eq; h])."""

    P: sp.csc_matrix
    q: np.ndarray
    A_eq: sp.csc_matrix
    b_eq: np.ndarray
    G: sp.csc_matrix
    h: np.ndarray

    @property
    def A(self) -> sp.csc_matrix:  # noqa: N802 (the QP's conventional name)
        return sp.vstack([self.A_eq, self.G], format="csc")

    @property
    def b(self) -> np.ndarray:
        return np.concatenate([self.b_eq, self.h])


@dataclass(frozen=True)
class ReferenceSolution:
    """forces (4, 3) world N = u_0; predicted (N, 12) = x_1..x_N; slacks (N, 5); z all variables."""

    forces: np.ndarray
    predicted: np.ndarray
    slacks: np.ndarray
    z: np.ndarray


def plane_rotation(normal: np.ndarray) -> np.ndarray:
    """Columns = plane-frame axes in the world: x = world x projected on the plane, z = normal."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n) * np.sign(n[2])
    x = np.array([1.0, 0.0, 0.0]) - n * n[0]
    if np.linalg.norm(x) < 1e-9:
        x = np.array([0.0, 1.0, 0.0]) - n * n[1]
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


def _rz(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _skew(r: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def discrete_model(
    params: MpcParams, yaw: float, levers: np.ndarray
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_d, B_d, C_d) of the yaw-only single rigid body, discretised by a matrix exponential."""
    from scipy.linalg import expm

    rz = _rz(yaw)
    inv_i = rz @ np.linalg.inv(params.inertia) @ rz.T
    Ac = np.zeros((12, 12))
    Ac[0:3, 6:9] = rz.T
    Ac[3:6, 9:12] = np.eye(3)
    Bc = np.zeros((12, 12))
    for leg in range(4):
        Bc[6:9, 3 * leg : 3 * leg + 3] = inv_i @ _skew(levers[leg])
        Bc[9:12, 3 * leg : 3 * leg + 3] = np.eye(3) / params.mass
    cc = np.zeros(12)
    cc[11] = -GRAVITY
    # Augmented exponential: exact ZOH for the input and the constant gravity term.
    M = np.zeros((25, 25))
    M[:12, :12] = Ac
    M[:12, 12:24] = Bc
    M[:12, 24] = cc
    E = expm(M * params.dt)
    return E[:12, :12], E[:12, 12:24], E[:12, 24]


def build_qp(params: MpcParams, problem: MpcProblem) -> ReferenceQp:
    """Assembles the QP of ``problem``; see the module docstring for the layout."""
    N = params.horizon
    x0 = np.asarray(problem.x0, dtype=float)
    x_ref = np.asarray(problem.x_ref, dtype=float).reshape(N, 12)
    levers = np.asarray(problem.foot_lever, dtype=float).reshape(N, 4, 3)
    contact = np.asarray(problem.contact, dtype=bool).reshape(N, 4)
    nx, nu, ns = 12 * N, 12 * N, 5 * N
    nz = nx + nu + ns

    def ix(k: int) -> slice:  # x_k, k = 1..N
        return slice(12 * (k - 1), 12 * k)

    def iu(k: int) -> slice:  # u_k, k = 0..N-1
        return slice(nx + 12 * k, nx + 12 * (k + 1))

    def islack(k: int, s: int) -> int:  # k = 1..N
        return nx + nu + 5 * (k - 1) + s

    # QP states are relative to x0's yaw and position.
    origin = np.zeros(12)
    origin[2] = x0[2]
    origin[3:6] = x0[3:6]
    Qd = np.asarray(params.q_weights, dtype=float)
    diag = np.concatenate(
        [
            np.tile(2 * Qd, N),
            np.full(nu, 2 * params.r_weight),
            np.full(ns, 2 * params.slack_quadratic),
        ]
    )
    P = sp.diags(diag, format="csc")
    q = np.zeros(nz)
    q[:nx] = (-2 * Qd * (x_ref - origin)).ravel()
    q[nx + nu :] = params.slack_linear

    def yaw_at(k: int) -> float:
        return float(x0[2] if k == 0 else x_ref[k - 1, 2])

    # Equalities: dynamics, then swing rows.
    Aeq = np.zeros((24 * N, nz))
    beq = np.zeros(24 * N)
    for k in range(N):
        Ad, Bd, Cd = discrete_model(params, yaw_at(k), levers[k])
        rows = slice(12 * k, 12 * (k + 1))
        Aeq[rows, ix(k + 1)] = np.eye(12)
        Aeq[rows, iu(k)] = -Bd
        if k == 0:
            beq[rows] = Ad @ (x0 - origin) + Cd
        else:
            Aeq[rows, ix(k)] = -Ad
            beq[rows] = Cd
        for leg in range(4):
            if not contact[k, leg]:
                for j in range(3):
                    r = 12 * N + 12 * k + 3 * leg + j
                    Aeq[r, nx + 12 * k + 3 * leg + j] = 1.0

    # Inequalities.
    n_ineq = 24 * N + N + 4 * N + ns
    G = np.zeros((n_ineq, nz))
    h = np.zeros(n_ineq)
    R = plane_rotation(problem.plane_normal)
    t1, t2, nrm = R[:, 0], R[:, 1], R[:, 2]
    mu = params.mu
    cone = np.array([t1 - mu * nrm, -t1 - mu * nrm, t2 - mu * nrm, -t2 - mu * nrm, nrm, -nrm])
    for k in range(N):
        for leg in range(4):
            r0 = 24 * k + 6 * leg
            cols = slice(nx + 12 * k + 3 * leg, nx + 12 * k + 3 * leg + 3)
            G[r0 : r0 + 6, cols] = cone
            if contact[k, leg]:
                h[r0 : r0 + 6] = [0, 0, 0, 0, params.f_max, -params.f_min]
            else:
                h[r0 : r0 + 6] = [1, 1, 1, 1, params.f_max, 1]
    glob0, loc0, sl0 = 24 * N, 25 * N, 29 * N
    for k in range(1, N + 1):
        xs = ix(k).start
        rg = glob0 + k - 1
        G[rg, islack(k, 0)] = -1.0
        if problem.hazard is not None and params.global_cbf:
            d = np.asarray(problem.hazard[0], dtype=float)
            s_prime = np.asarray(problem.hazard[1], dtype=float)
            a = params.alpha_global
            # d.v_k + a d.p_k <= a (d.S' - gamma)
            G[rg, xs + 9 : xs + 11] = d
            G[rg, xs + 3 : xs + 5] = a * d
            h[rg] = a * (d @ (s_prime - origin[3:5]) - params.gamma)
        else:
            h[rg] = 1.0
        c, s = np.cos(yaw_at(k)), np.sin(yaw_at(k))
        rates = {"pitch": np.array([-s, c]), "roll": np.array([c, s])}
        fr, fl, rr, rl_ = contact[k - 1]
        held = {"pitch": (fr or fl) and (rr or rl_), "roll": (fr or rr) and (fl or rl_)}
        for r in range(4):
            rl = loc0 + 4 * (k - 1) + r
            G[rl, islack(k, 1 + r)] = -1.0
            axis = "pitch" if r < 2 else "roll"
            if problem.slope is None or not params.local_cbf or not held[axis]:
                h[rl] = 1.0
                continue
            centre = problem.slope[0] if axis == "pitch" else problem.slope[1]
            delta = params.delta_pitch if axis == "pitch" else params.delta_roll
            upper = r % 2 == 1
            sign = 1.0 if upper else -1.0
            limit = centre + delta if upper else centre - delta
            al = params.alpha_local
            G[rl, xs + 6 : xs + 8] = sign * rates[axis]
            G[rl, xs + (1 if axis == "pitch" else 0)] = sign * al
            h[rl] = sign * al * limit
        for s_ in range(5):
            G[sl0 + 5 * (k - 1) + s_, islack(k, s_)] = -1.0
    return ReferenceQp(P=P, q=q, A_eq=sp.csc_matrix(Aeq), b_eq=beq, G=sp.csc_matrix(G), h=h)


SOLVER_SETTINGS = {
    "clarabel": {"tol_gap_abs": 1e-9, "tol_gap_rel": 1e-9, "tol_feas": 1e-9, "max_iter": 200},
    "osqp": {
        "eps_abs": 1e-9,
        "eps_rel": 1e-9,
        "max_iter": 200000,
        "polishing": True,
        "verbose": False,
    },
}
"""Backend settings of :func:`solve_reference` (tight: the reference must be accurate)."""

#: The optional dependency group that installs the reference's QP solvers.
REFERENCE_EXTRA = "reference"


def _qpsolvers(solver: str) -> Any:
    """The :mod:`qpsolvers` module with backend ``solver`` available; ImportError naming the
    ``reference`` extra when either is missing."""
    hint = f"pip install 'proprio_safe[{REFERENCE_EXTRA}]'"
    try:
        import qpsolvers
    except ImportError as exc:
        raise ImportError(
            f"proprio_safe.mpc_reference solves through qpsolvers, which is not installed; "
            f"it is the '{REFERENCE_EXTRA}' extra: {hint}"
        ) from exc
    if solver not in SOLVER_SETTINGS:
        raise ValueError(f"solver {solver!r} (expected one of {sorted(SOLVER_SETTINGS)})")
    if solver not in qpsolvers.available_solvers:
        raise ImportError(
            f"qpsolvers backend {solver!r} is not installed (available: "
            f"{sorted(qpsolvers.available_solvers)}); it is in the '{REFERENCE_EXTRA}' extra: "
            f"{hint}"
        )
    return qpsolvers


def solve_qp(
    qp: ReferenceQp,
    params: MpcParams,
    x0: np.ndarray,
    solver: str = "clarabel",
    **settings: Any,
) -> Optional[ReferenceSolution]:
    """Solves ``qp`` (built for initial state ``x0``) with qpsolvers; None if it failed.

    Raises ImportError naming the ``reference`` extra when qpsolvers or the backend is missing,
    ValueError for a backend other than "clarabel" or "osqp"."""
    qpsolvers = _qpsolvers(solver)
    opts = dict(SOLVER_SETTINGS[solver])
    opts.update(settings)
    z = qpsolvers.solve_qp(qp.P, qp.q, qp.G, qp.h, qp.A_eq, qp.b_eq, solver=solver, **opts)
    if z is None or not np.all(np.isfinite(z)):
        return None
    N = params.horizon
    nx = 12 * N
    origin = np.zeros(12)
    origin[2] = x0[2]
    origin[3:6] = x0[3:6]
    return ReferenceSolution(
        forces=z[nx : nx + 12].reshape(4, 3),
        predicted=z[:nx].reshape(N, 12) + origin,
        slacks=z[2 * nx :].reshape(N, 5),
        z=z,
    )


def solve_reference(
    params: MpcParams, problem: MpcProblem, solver: str = "clarabel", **settings: Any
) -> Optional[ReferenceSolution]:
    """Builds and solves the QP of ``problem`` with backend ``solver`` ("clarabel" or "osqp")."""
    x0 = np.asarray(problem.x0, dtype=float)
    return solve_qp(build_qp(params, problem), params, x0, solver, **settings)


def random_problem(rng: np.random.Generator, params: MpcParams) -> MpcProblem:
    """A varied instance: Go1-sized body trotting or standing on a plane tilted up to 25 deg,
    commanded up to 1 m/s and 1 rad/s, with a hazard 0.3-1.2 m ahead and the slope rows active."""
    N, dt = params.horizon, params.dt
    tilt = rng.uniform(0.0, np.deg2rad(25.0))
    az = rng.uniform(-np.pi, np.pi)
    normal = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
    plane_d = rng.uniform(-0.2, 0.2)

    def ground(x: float, y: float) -> float:
        return -(normal[0] * x + normal[1] * y + plane_d) / normal[2]

    yaw = rng.uniform(-np.pi, np.pi)
    cy, sy = np.cos(yaw), np.sin(yaw)
    nb = np.array([cy * normal[0] + sy * normal[1], -sy * normal[0] + cy * normal[1]])
    slope_pitch = float(np.arctan2(nb[0], normal[2]))
    slope_roll = float(np.arcsin(np.clip(-nb[1], -1, 1)))
    p = rng.uniform(-1, 1, 2)
    height = rng.uniform(0.26, 0.31)
    cmd_body = np.array([rng.uniform(-1, 1), rng.uniform(-0.3, 0.3)])
    yaw_rate = rng.uniform(-1, 1)
    cmd = _rz(yaw)[:2, :2] @ cmd_body
    x0 = np.zeros(12)
    x0[0:3] = [slope_roll + rng.uniform(-0.05, 0.05), slope_pitch + rng.uniform(-0.05, 0.05), yaw]
    x0[3:6] = [p[0], p[1], ground(*p) + height]
    x0[6:9] = rng.uniform(-0.3, 0.3, 3)
    x0[9:12] = np.append(cmd, 0.0) + rng.uniform(-0.2, 0.2, 3)
    x_ref = np.zeros((N, 12))
    levers = np.zeros((N, 4, 3))
    # trot 70 %, pace 10 %, bound 10 % (line supports: the local rows of one axis go inactive),
    # stand 10 %
    u_gait = rng.uniform()
    gait = "trot" if u_gait < 0.7 else "pace" if u_gait < 0.8 else "bound" if u_gait < 0.9 else ""
    phase = int(rng.integers(0, 10))
    contact = np.ones((N, 4), dtype=bool)
    for k in range(N):
        t = dt * (k + 1)
        pk = p + cmd * t
        x_ref[k, 0:3] = [slope_roll, slope_pitch, yaw + yaw_rate * t]
        x_ref[k, 3:6] = [pk[0], pk[1], ground(*pk) + 0.29]
        x_ref[k, 8] = yaw_rate
        x_ref[k, 9:11] = cmd
        rz = _rz(yaw + yaw_rate * dt * k)
        for leg in range(4):
            b = np.array([0.19, 0.13]) * LEVER_SIGNS[leg] + rng.uniform(
                [-0.05, -0.03], [0.05, 0.03]
            )
            levers[k, leg] = np.append(rz[:2, :2] @ b, -height)
        first = ((k + phase) // 5) % 2 == 0
        if gait == "trot":
            contact[k] = [first, not first, not first, first]
        elif gait == "pace":
            contact[k] = [first, not first, first, not first]
        elif gait == "bound":
            contact[k] = [first, first, not first, not first]
    d = cmd / np.linalg.norm(cmd) if np.linalg.norm(cmd) > 1e-3 else np.array([1.0, 0.0])
    hazard = (d, p + d * rng.uniform(0.3, 1.2))
    return MpcProblem(
        x0=x0,
        x_ref=x_ref,
        foot_lever=levers,
        contact=contact,
        plane_normal=normal,
        plane_d=plane_d,
        hazard=hazard,
        slope=(slope_pitch, slope_roll),
    )


RESOLVE_S = 8 * 0.002
"""Time between two re-solves of the controller (``mpc.solve_every_ticks`` x 0.002 s), s: the
step of :func:`receding_problem`."""

TROT_PERIOD_S = 0.34
"""Trot period of :func:`receding_problem`, s (the controller's default gait)."""


def receding_problem(step: int, params: MpcParams) -> MpcProblem:
    """Instance ``step`` of a receding-horizon sequence, the same as the Rust benchmarks'
    ``fill_receding`` (benches/common/mpc_instances.rs): a trotting Go1 re-solved every 16 ms
    while it walks at 0.5 m/s up a 10 deg plane turning at 0.2 rad/s, the trunk rocking at the
    gait frequency; consecutive instances differ as the closed loop's do. Slope rows, no hazard.
    Solved in order, each can start from the previous one's active set (``mpc.active_set``)."""
    N, dt = params.horizon, params.dt
    t0 = step * RESOLVE_S
    tilt = np.deg2rad(10.0)
    normal = np.array([-np.sin(tilt), 0.0, np.cos(tilt)])
    speed, yaw_rate, height = 0.5, 0.2, 0.28

    def ground(x: float, y: float) -> float:
        return -(normal[0] * x + normal[1] * y) / normal[2]

    def pose(t: float) -> tuple[float, np.ndarray, np.ndarray]:
        yaw = yaw_rate * t
        r = speed / yaw_rate
        return (yaw, np.array([r * np.sin(yaw), r * (1.0 - np.cos(yaw))]),
                np.array([speed * np.cos(yaw), speed * np.sin(yaw)]))

    yaw, p, v = pose(t0)
    cy, sy = np.cos(yaw), np.sin(yaw)
    nb = np.array([cy * normal[0] + sy * normal[1], -sy * normal[0] + cy * normal[1]])
    slope_pitch = float(np.arctan2(nb[0], normal[2]))
    slope_roll = float(np.arcsin(np.clip(-nb[1], -1, 1)))
    w = np.sin(2.0 * np.pi * t0 / TROT_PERIOD_S)
    x0 = np.zeros(12)
    x0[0:3] = [slope_roll + 0.03 * w, slope_pitch - 0.03 * w, yaw]
    x0[3:6] = [p[0], p[1], ground(*p) + height + 0.005 * w]
    x0[6:9] = [0.1 * w, -0.1 * w, yaw_rate]
    x0[9:11] = [v[0] + 0.05 * w, v[1]]
    x_ref = np.zeros((N, 12))
    levers = np.zeros((N, 4, 3))
    contact = np.ones((N, 4), dtype=bool)
    for k in range(N):
        t = t0 + dt * (k + 1)
        yaw_k, p_k, v_k = pose(t)
        x_ref[k, 0:3] = [slope_roll, slope_pitch, yaw_k]
        x_ref[k, 3:6] = [p_k[0], p_k[1], ground(*p_k) + height]
        x_ref[k, 8] = yaw_rate
        x_ref[k, 9:11] = v_k
        ts = t0 + dt * k
        phase = (ts / TROT_PERIOD_S) % 1.0
        first = phase < 0.5
        contact[k] = [first, not first, not first, first]
        into_stance = (phase % 0.5) * TROT_PERIOD_S
        rz = _rz(pose(ts)[0])
        for leg in range(4):
            shift = np.array([0.04 - speed * into_stance, 0.0])
            b = np.array([0.19, 0.13]) * LEVER_SIGNS[leg] + shift
            levers[k, leg] = np.append(rz[:2, :2] @ b, -height)
    return MpcProblem(x0=x0, x_ref=x_ref, foot_lever=levers, contact=contact,
                      plane_normal=normal, plane_d=0.0, hazard=None,
                      slope=(slope_pitch, slope_roll))
