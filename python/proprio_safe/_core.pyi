"""Type stubs of the Rust extension module ``proprio_safe._core``."""

from typing import Any, Optional, Sequence, Tuple

from numpy.typing import ArrayLike

__version__: str

class Mpc:
    """Convex single-rigid-body MPC over ground reaction forces with global and local CBF rows
    (paper Sec. IV, eq. MPC), solved by clarabel; set up once, updated in place every solve.

    State x = [roll, pitch, yaw, p_com (3), omega (3), v_com (3)] in rad, m, rad/s, m/s (world
    frame except the Euler angles); forces in the world frame, N, leg order FR, FL, RR, RL.
    Every argument left at None takes the Rust default:
    horizon 10, dt 0.034 s, q_weights (50, 50, 50, 50, 50, 200, 1, 1, 10, 10, 20, 10),
    r_weight 1e-5, mass 12.743 kg, inertia Go1 composite at the home pose (body frame, kg m^2),
    mu 0.5, f_min 0 N, f_max 150 N, gamma 0.15 m, alpha_global 1.5 1/s, alpha_local 0.5 1/s,
    delta_pitch = delta_roll = 10 deg (in rad), global_cbf = local_cbf = True,
    slack_linear 1e5, slack_quadratic 1e6 (penalty per CBF slack: lin s + quad s^2),
    tol 1e-7 (clarabel gap/feasibility tolerance), max_iter 50.
    Raises ValueError naming the field for an invalid configuration.
    """

    def __init__(
        self,
        horizon: Optional[int] = None,
        dt: Optional[float] = None,
        q_weights: Optional[Sequence[float]] = None,
        r_weight: Optional[float] = None,
        mass: Optional[float] = None,
        inertia: Optional[ArrayLike] = None,
        mu: Optional[float] = None,
        f_min: Optional[float] = None,
        f_max: Optional[float] = None,
        gamma: Optional[float] = None,
        alpha_global: Optional[float] = None,
        alpha_local: Optional[float] = None,
        delta_pitch: Optional[float] = None,
        delta_roll: Optional[float] = None,
        global_cbf: Optional[bool] = None,
        local_cbf: Optional[bool] = None,
        slack_linear: Optional[float] = None,
        slack_quadratic: Optional[float] = None,
        tol: Optional[float] = None,
        max_iter: Optional[int] = None,
    ) -> None: ...
    @property
    def config(self) -> dict[str, Any]:
        """The effective configuration (constructor keys; q_weights (12,), inertia (3, 3))."""
    def solve(
        self,
        x0: ArrayLike,
        x_ref: ArrayLike,
        foot_lever: ArrayLike,
        contact: ArrayLike,
        plane_normal: Sequence[float],
        plane_d: float,
        hazard: Optional[Tuple[Sequence[float], Sequence[float]]] = None,
        slope: Optional[Tuple[float, float]] = None,
    ) -> dict[str, Any]:
        """Updates the QP in place and solves it (the GIL is released during the solve).

        x0 (12,): current state. x_ref (N, 12): references of x_1..x_N. foot_lever (N, 4, 3):
        foot minus COM in the world at steps 0..N-1, m. contact (N, 4) bool: stance flags.
        plane_normal (3,), plane_d: support plane n.p + d = 0 (normalised here); the friction
        pyramid is in its frame. hazard: (d_xy unit commanded direction, S'_xy boundary point)
        for the global CBF d.(S' - p) >= gamma, or None. slope: (pitch, roll) of the estimated
        slope in rad for the local CBF, or None.

        Returns {"forces" (4, 3) u_0 in N, "status" str ("Solved", "AlmostSolved" or
        "Failed(<clarabel status>; fallback=last_good|equal_load)"), "relaxed" bool (some CBF
        slack > 1e-6), "max_slack" float, "iterations" int, "solve_time_s" float,
        "predicted" (N, 12) x_1..x_N}. Forces are always finite. Raises ValueError naming the
        field (e.g. "mpc.x_ref[3][5]") for bad input.
        """
    def qp_data(self) -> dict[str, Any]:
        """The QP of the last solve: minimise 1/2 z'Pz + q'z s.t. A z + s = b with the first
        "zero_cone" rows equalities and the last "nonneg_cone" rows A z <= b. "P" (upper
        triangular) and "A" are dicts {"data", "indices", "indptr", "shape"} of CSC parts;
        "q" and "b" arrays. Yaw and position of the QP's states are relative to x0.
        """
