"""Type stubs of the Rust extension module ``proprio_safe._core``.

Conventions: SI units, radians; world frame z up; body frame x forward, y left; legs in the order
FR, FL, RR, RL; quaternions (w, x, y, z), body to world. Feet are foot-sphere centres.
"""

from typing import Any, Optional, Protocol, Sequence, Tuple, Union, final

import numpy as np
from numpy.typing import ArrayLike, NDArray
from typing_extensions import Self

__all__ = [
    "ConfigError",
    "ContactClassifier",
    "Controller",
    "Estimate",
    "Estimator",
    "InputError",
    "MotorLaw",
    "Mpc",
    "GRAVITY",
    "ProprioSafeError",
    "Proprioception",
    "SensorReadings",
    "SolverError",
    "Status",
    "TerrainMap",
    "__build__",
    "__version__",
    "check_command",
    "command_defaults",
    "composite_inertia",
    "config_schema",
    "find_hazard",
    "foot_jacobian",
    "foot_position",
    "inverse_kinematics",
    "normalize_config",
]
__version__: str
#: The core's build: version, target (triple), profile (release/debug), features.
__build__: dict[str, str]
#: Gravitational acceleration of every model in the package, m/s^2 (one constant, robot.rs).
GRAVITY: float

class ProprioSafeError(Exception):
    """Base class of every error raised by proprio_safe."""

class ConfigError(ProprioSafeError, ValueError):
    """A configuration value was unknown, of the wrong kind, out of range or inconsistent."""

class InputError(ProprioSafeError, ValueError):
    """A per-tick input (sensor reading, command, base state) was missing, mis-shaped or bad."""

class SolverError(ProprioSafeError):
    """The QP solver failed to set up or to return a usable solution."""

def config_schema() -> dict[str, dict[str, dict[str, Any]]]:
    """The configuration schema: {table ("" = top-level keys): {key: spec}}. Each spec has
    ``kind`` ("bool", "int", "float", "optional_int", "floats", "choice"), ``default``,
    ``unit``, ``doc``, ``bounds`` (lo, hi) and ``open`` (lo open, hi open) for numbers,
    ``choices`` for names, ``length`` for arrays (None where it does not apply)."""

def normalize_config(config: Optional[dict[str, Any]] = None) -> dict[str, Any]:
    """The full, validated configuration of a partial nested dict (absent keys take the
    defaults), as the controller will run it. Raises ConfigError naming an unknown key (and
    the valid ones), a value of the wrong kind, or a value outside its bounds."""

class _CommandLike(Protocol):
    """What the core reads of a command (``proprio_safe.Command``), by attribute."""

    @property
    def vx(self) -> float: ...
    @property
    def vy(self) -> float: ...
    @property
    def yaw_rate(self) -> float: ...
    @property
    def body_height(self) -> float: ...
    @property
    def gait(self) -> str: ...
    @property
    def pitch(self) -> float: ...
    @property
    def roll(self) -> float: ...

def check_command(command: _CommandLike) -> None:
    """Checks a command: finite, in the documented ranges, a known gait. Raises InputError."""

def command_defaults() -> dict[str, Any]:
    """The default command: vx, vy, yaw_rate, body_height, gait, pitch, roll."""

def foot_position(leg: int, q: ArrayLike) -> NDArray[np.float64]:
    """Foot-centre position of one leg in the trunk frame, m, shape (3,).

    ``leg`` is the SDK leg index (0 FR, 1 FL, 2 RR, 3 RL); ``q`` the joint angles (hip, thigh,
    calf) in rad, 3 finite values. The position is relative to the trunk origin, x forward, y left.
    Raises ValueError naming ``leg`` or ``q`` on bad input.
    """

def foot_jacobian(leg: int, q: ArrayLike) -> NDArray[np.float64]:
    """Jacobian d(foot position)/dq of one leg in the trunk frame, m/rad, shape (3, 3).

    Column j belongs to joint j (hip, thigh, calf). Same inputs as :func:`foot_position`.
    """

def inverse_kinematics(leg: int, p: ArrayLike) -> NDArray[np.float64]:
    """Joint angles (hip, thigh, calf) in rad that put the foot centre of ``leg`` at ``p``.

    ``p`` is in the trunk frame, m. Branch: foot below the hip, knee bent backwards (calf < 0).
    Raises ValueError naming the leg's target if it is out of reach (closer to the hip axis than
    0.08 m, or a thigh-joint-to-foot distance outside the URDF knee range, about 0.069-0.385 m).
    Hip and thigh joint limits are not checked.
    """

def composite_inertia(
    q: ArrayLike,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Whole-robot mass properties from the URDF link data at one joint configuration.

    ``q``: 12 joint angles in SDK order (FR, FL, RR, RL; hip, thigh, calf each), rad.
    Returns ``(mass, com, inertia)``: total mass in kg (13.100), the centre of mass in the trunk
    frame relative to the trunk origin in m, shape (3,), and the inertia about that centre of mass
    in trunk axes in kg m^2, shape (3, 3). Includes trunk, IMU link, hips, thighs, calves, feet and
    the 12 rotors.
    """
@final
class Estimate:
    """One tick's state and terrain estimate, read by attribute (each converted when read);
    ``to_dict()`` gives every attribute in one dict (for logs)."""

    @property
    def position(self) -> NDArray[np.float64]:
        """Trunk position (3,), world, m."""
    @property
    def velocity(self) -> NDArray[np.float64]:
        """Trunk velocity (3,), world, m/s."""
    @property
    def rotation(self) -> NDArray[np.float64]:
        """Body-to-world rotation (3, 3)."""
    @property
    def omega_world(self) -> NDArray[np.float64]:
        """Angular velocity (3,), world, rad/s."""
    @property
    def foot_pos_world(self) -> NDArray[np.float64]:
        """Foot centres (4, 3), world, m."""
    @property
    def contact_prob(self) -> NDArray[np.float64]:
        """Fused contact probabilities (4,) (paper eq. 3)."""
    @property
    def contact(self) -> NDArray[np.bool_]:
        """Contact decisions (4,)."""
    @property
    def plane_normal(self) -> NDArray[np.float64]:
        """Unit normal (3,) of the support plane n . p + d = 0, n_z > 0."""
    @property
    def plane_d(self) -> float:
        """Offset d of the support plane, m."""
    @property
    def plane_cells(self) -> int:
        """Map cells the plane fit used (0: the feet fallback)."""
    @property
    def plane_from_map(self) -> bool:
        """Whether the plane came from the map."""
    @property
    def rejected_inputs(self) -> int:
        """Inputs rejected so far (non-finite or implausible)."""
    @property
    def stale_imu_samples(self) -> int:
        """Repeated IMU samples seen so far."""
    @property
    def plane_misfit_ticks(self) -> int:
        """Ticks so far on which the mapped ground near some foot lay more than 2 cm below the
        support plane (a step down the feet straddle, stairs), so the estimator weakened the
        height rows of the feet over it."""
    @property
    def sole_sink(self) -> float:
        """Estimated sink of a loaded foot, m."""
    def to_dict(self) -> dict[str, Any]:
        """Every attribute in one dict (arrays as numpy arrays)."""

@final
class Estimator:
    """Contact + 18-state Kalman filter + terrain map (paper Sec. III), one ``step`` per tick.

    ``config`` is the controller's nested configuration dict (as :class:`Controller` takes it;
    absent keys keep the core's defaults, see :func:`config_schema`); the estimator reads its
    ``contact`` and ``estimator`` tables. Raises ConfigError naming the key for an unknown key
    or a bad value.
    """

    def __new__(cls, config: Optional[dict[str, Any]] = None) -> Self: ...
    def reset(self, position: ArrayLike, quaternion: ArrayLike, foot_pos_body: ArrayLike) -> None:
        """Restart at trunk ``position`` (3,) world m, ``quaternion`` (4,), feet ``foot_pos_body``
        (4, 3) in the body frame, at rest, empty map; the robot is assumed to stand on its feet."""
    def step(
        self,
        quaternion: ArrayLike,
        gyro: ArrayLike,
        accel: ArrayLike,
        foot_pos_body: ArrayLike,
        foot_vel_body: ArrayLike,
        foot_force: ArrayLike,
        dt: float,
        scheduled_swing: Optional[Sequence[bool]] = None,
        foot_roll_velocity: Optional[ArrayLike] = None,
    ) -> Estimate:
        """One tick. Inputs: IMU quaternion (4,), gyro (3,) body rad/s, accelerometer specific
        force (3,) body m/s^2, feet relative to the trunk (4, 3) body m and their sole-point
        velocities (4, 3) body m/s, foot force readings (4,) sensor units, dt s; the legs the
        controller swings (4 bools, default none) and the feet centres' rolling velocities
        (4, 3) world m/s (default zeros).

        Returns the estimate (:class:`Estimate`).

        Raises:
            ValueError: non-finite or implausible input, naming the field (e.g.
                ``estimator.foot_force[2]``); the estimate is left unchanged.
        """
    def output(self) -> Estimate:
        """The last estimate (as ``step`` returns it)."""
    def map_arrays(self) -> dict[str, Any]:
        """The map: ``heights`` (H, W) m with NaN for unknown, ``confidence`` (H, W), ``known``
        (H, W) bool, ``x0``, ``y0`` (world position of the lower-left corner, m), ``resolution``.
        Row j is y, column i is x: cell [j, i] is centred at
        (x0 + (i + 0.5) r, y0 + (j + 0.5) r)."""
    def map_height_at(self, x: float, y: float) -> Optional[float]:
        """Height of the known map cell containing (x, y), or None."""
    def find_hazard(
        self,
        direction: ArrayLike,
        h_thr: Optional[float] = None,
        l_min: Optional[float] = None,
        l_max: Optional[float] = None,
        theta_thr: Optional[float] = None,
        half_width: Optional[float] = None,
    ) -> Optional[dict[str, Any]]:
        """Hazard along ``direction`` (2,) from the current position on the current plane; see
        :func:`find_hazard`."""

@final
class TerrainMap:
    """Standalone terrain estimator: footholds + map method + support plane.

    ``config``: the controller's nested configuration dict; the map reads the terrain keys of
    its ``estimator`` table (``map_method``, ``resolution``, ``map_size``, ``foot_radius``).
    Raises ConfigError naming the key for an unknown key or a bad value.
    """

    def __new__(cls, config: Optional[dict[str, Any]] = None) -> Self: ...
    def recentre(self, x: float, y: float) -> None:
        """Scroll the window if (x, y) is farther than ``recentre_distance`` from its centre."""
    def update(self, feet: ArrayLike, prob: ArrayLike) -> None:
        """One update: foot centres (4, 3) world m and contact probabilities (4,) in [0, 1].
        A foot with prob >= ``foothold_min_prob`` is a foothold; others keep their last one."""
    def fit_plane(
        self,
        base_xy: ArrayLike,
        yaw: float = 0.0,
        feet: Optional[ArrayLike] = None,
        contact: Optional[list[bool]] = None,
    ) -> dict[str, Any]:
        """Support plane under a body at ``base_xy`` (2,) with heading ``yaw``: PCA over the map
        cells in the yawed footprint (eq. 2). ``feet`` (4, 3) / ``contact`` (4,) are the fallback
        (default: the footholds). Returns ``normal`` (3,), ``d``, ``cells``, ``from_map``."""
    def arrays(self) -> dict[str, Any]:
        """The map as arrays (see :meth:`Estimator.map_arrays`)."""
    def height_at(self, x: float, y: float) -> Optional[float]:
        """Height of the known cell containing (x, y), or None."""
    @property
    def known_count(self) -> int:
        """Number of known cells."""
    @property
    def resolution(self) -> float:
        """Cell side, m."""

def find_hazard(
    terrain_map: Union[TerrainMap, Estimator],
    position: ArrayLike,
    direction: ArrayLike,
    plane_normal: ArrayLike,
    plane_d: float,
    h_thr: Optional[float] = None,
    l_min: Optional[float] = None,
    l_max: Optional[float] = None,
    theta_thr: Optional[float] = None,
    half_width: Optional[float] = None,
) -> Optional[dict[str, Any]]:
    """Hazard search (paper Sec. IV-A): from P = (position xy, support-plane height there) along
    ``direction`` (2,), the closest known cell S within ``half_width`` m of the ray with
    ``l_min <= |S_xy - P_xy| <= l_max`` and ``|P_z - S_z| > h_thr``; S' is S moved towards the
    robot onto the plane by ``|S_z - plane(S_xy)| / tan(theta_thr)``. Parameters left at None
    take the core's defaults (the ``[safety]`` keys of the same names, ``half_width`` being
    ``corridor_half_width``; see ``config_schema()``).
    Returns ``{"s": (3,), "s_prime": (3,), "distance": l}`` or None when no known cell qualifies."""


@final
class Mpc:
    """Convex single-rigid-body MPC over ground reaction forces with global and local CBF rows
    (paper Sec. IV, eq. MPC), solved by clarabel; set up once, updated in place every solve.

    State x = [roll, pitch, yaw, p_com (3), omega (3), v_com (3)] in rad, m, rad/s, m/s (world
    frame except the Euler angles); forces in the world frame, N, leg order FR, FL, RR, RL.
    ``config`` is the controller's nested configuration dict (as :class:`Controller` takes it;
    absent keys keep the core's defaults, see :func:`config_schema`): the MPC reads its ``mpc``
    table (``formulation`` "full", "sparse" or "condensed": the same QP with all variables,
    without swing forces and inactive CBF rows, or with the states also eliminated; see
    docs/mpc_qp.md), the CBF keys of ``safety`` and the top-level ``mass``. The inertia is the
    robot model's composite at the home pose. Raises ConfigError naming the key for an unknown
    key or a bad value.
    """

    def __new__(cls, config: Optional[dict[str, Any]] = None) -> Self: ...
    def config(self) -> dict[str, Any]:
        """The configuration as the full nested dict (the keys the constructor takes)."""
    @property
    def inertia(self) -> NDArray[np.float64]:
        """Body-frame inertia about the centre of mass (3, 3), kg m^2 (not a configuration
        key: the robot model's composite at the home pose)."""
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
        slack > 1e-6), "max_slack" float, "iterations" int (0 from the predicted active set),
        "from_active_set" bool, "solve_time_s" float,
        "predicted" (N, 12) x_1..x_N, "force_plan" (N, 4, 3) the forces of every step of the
        last usable solve, zero for swing legs}. Forces are always finite. Raises ValueError
        naming the field (e.g. "mpc.x_ref[3][5]") for bad input.
        """
    def qp_data(self) -> dict[str, Any]:
        """The QP of the last solve: minimise 1/2 z'Pz + q'z s.t. A z + s = b with the first
        "zero_cone" rows equalities and the last "nonneg_cone" rows A z <= b. "P" (upper
        triangular) and "A" are dicts {"data", "indices", "indptr", "shape"} of CSC parts;
        "q" and "b" arrays. Yaw and position of the QP's states are relative to x0. For the
        "sparse" and "condensed" formulations it is the reduced QP of the last pattern.
        """


class _LowStateLike(Protocol):
    """What the controller reads of a LowState (``proprio_safe.LowState``), by attribute."""

    @property
    def quaternion(self) -> ArrayLike: ...
    @property
    def gyroscope(self) -> ArrayLike: ...
    @property
    def accelerometer(self) -> ArrayLike: ...
    @property
    def q(self) -> ArrayLike: ...
    @property
    def dq(self) -> ArrayLike: ...
    @property
    def foot_force(self) -> ArrayLike: ...

class _BaseStateLike(Protocol):
    """What the controller reads of a supplied base state (``proprio_safe.BaseState``)."""

    @property
    def position(self) -> ArrayLike: ...
    @property
    def quaternion(self) -> ArrayLike: ...
    @property
    def velocity_world(self) -> ArrayLike: ...
    @property
    def omega_body(self) -> ArrayLike: ...
    @property
    def plane_normal(self) -> ArrayLike: ...
    @property
    def plane_d(self) -> float: ...


@final
class Status:
    """Diagnostics of one controller tick, read by attribute (each converted when read).
    Vectors are lists: positions m, velocities m/s, forces N (world, leg order), angles rad."""

    @property
    def state_source(self) -> str: ...
    @property
    def tick(self) -> int: ...
    @property
    def base_position(self) -> list[float]: ...
    @property
    def base_velocity(self) -> list[float]: ...
    @property
    def rpy(self) -> list[float]: ...
    @property
    def plane_normal(self) -> list[float]: ...
    @property
    def plane_d(self) -> float: ...
    @property
    def contacts(self) -> list[bool]: ...
    @property
    def scheduled_swing(self) -> list[bool]: ...
    @property
    def forces(self) -> list[list[float]]: ...
    @property
    def mpc_solves(self) -> int: ...
    @property
    def qp_relaxed_count(self) -> int: ...
    @property
    def mpc_failures(self) -> int: ...
    @property
    def mpc_active_set_solves(self) -> int:
        """Solves answered from the predicted active set (KKT-verified), without clarabel's
        interior-point iterations."""
        ...
    @property
    def last_solve_time_s(self) -> float: ...
    @property
    def last_iterations(self) -> int: ...
    @property
    def last_mpc_status(self) -> str:
        """"not_solved", "solved", "almost_solved" or "failed:<solver status>"."""
    @property
    def torque_saturations(self) -> int: ...
    @property
    def estimate_position(self) -> list[float]: ...
    @property
    def estimate_velocity(self) -> list[float]: ...
    @property
    def estimate_plane_normal(self) -> list[float]: ...
    @property
    def estimate_plane_d(self) -> float: ...
    @property
    def contact_prob(self) -> list[float]: ...
    @property
    def contact_estimate(self) -> list[bool]: ...
    @property
    def plane_cells(self) -> int: ...
    @property
    def stale_imu_samples(self) -> int:
        """IMU samples found repeated (stale) since construction; the filter predicted without
        them."""
    @property
    def plane_misfit_ticks(self) -> int:
        """Ticks since construction on which the mapped ground near some foot lay more than 2 cm
        below the support plane (the ground under the body not one plane: a step down the feet
        straddle, stairs), so the estimator weakened the height rows of the feet over it."""
    @property
    def hazard_solves(self) -> int: ...
    @property
    def trunk_below_plane_ticks(self) -> int:
        """Ticks whose trunk was at or below the support plane (the legs stepped in place)."""
    @property
    def foothold_fallbacks(self) -> int:
        """Leg-ticks whose foothold was unusable (out of reach, infeasible): stepped in place."""
    @property
    def ground_misses(self) -> int:
        """Stance feet that found no ground within the step-down depth (drops found)."""
    @property
    def ground_probes(self) -> int:
        """Stance feet that found no ground where expected and probed down (cells ahead
        provisionally drops until a step or a drop is told)."""
    @property
    def steps_down_found(self) -> int:
        """Probes that found a step down the map never held and wrote it into the map."""
    @property
    def footholds_off_drops(self) -> int:
        """Footholds moved off cells marked as drops."""
    @property
    def swing_raises(self) -> int:
        """Swings whose apex was raised to clear the mapped terrain."""
    @property
    def swing_clearance_fallbacks(self) -> int:
        """Swings that took the clearance's safe action (the highest apex)."""
    @property
    def step_touchdowns(self) -> int:
        """Swing feet that touched a step early and wrote it into the map."""
    @property
    def swing_casts(self) -> int:
        """Ball-triangle casts of the swing clearance since reset (its cost)."""
    @property
    def hazard(self) -> Optional[dict[str, Any]]:
        """The hazard found: ``s`` and ``s_prime`` (3,) m, ``distance`` m; or None."""
    @property
    def disturbance_linear(self) -> list[float]: ...
    @property
    def disturbance_angular(self) -> list[float]: ...
    @property
    def mpc_x0(self) -> list[float]: ...
    @property
    def mpc_x_ref0(self) -> list[float]: ...
    @property
    def mpc_x_pred0(self) -> list[float]: ...
    @property
    def mpc_execution(self) -> str:
        """"sync" or "async"."""
    @property
    def mpc_latency_ticks(self) -> Optional[int]: ...
    @property
    def mpc_problems(self) -> int: ...
    @property
    def mpc_dropped_problems(self) -> int: ...
    @property
    def mpc_stale_count(self) -> int: ...
    @property
    def mpc_fallback_count(self) -> int: ...
    @property
    def mpc_applied_step(self) -> Optional[int]: ...
    @property
    def mpc_fallback(self) -> Optional[str]:
        """None, "last_good" or "equal_load"."""
    @property
    def mpc_solution_age_s(self) -> Optional[float]: ...
    @property
    def mpc_wait_time_s(self) -> float: ...
    @property
    def repeated_states(self) -> int:
        """LowStates identical to the previous tick's bit for bit (a lost packet handed on
        again by the driver) since construction."""
    @property
    def force_calibrations(self) -> int:
        """Foot-force calibrations on the stand (known weight, four still feet) since
        construction."""
    @property
    def force_offsets(self) -> list[float]:
        """Current foot-force offset per leg, sensor units (air and stand)."""
    @property
    def force_gains(self) -> list[float]:
        """Current relative foot-force gain per leg (1: nominal), from the stand."""
    def to_dict(self) -> dict[str, Any]:
        """Every attribute in one dict (for logs)."""

@final
class Controller:
    """The Go1 locomotion controller: one 0.002 s tick per :meth:`step`.

    ``config`` is the nested dict of :meth:`proprio_safe.config.ControllerConfig.to_dict`
    (absent keys keep the defaults; ``mpc.execution`` "sync" | "async" and
    ``mpc.latency_ticks`` int | None choose where and when the MPC is solved). Raises
    ConfigError naming the key for an unknown key or a bad value. With
    ``mpc.execution = "async"`` the controller owns a solver thread, stopped and joined when
    the object is freed.
    """

    def __new__(
cls, config: Optional[dict[str, Any]] = None) -> Self: ...
    def config(self) -> dict[str, Any]:
        """The configuration the controller runs, as the full nested dict."""
    def reset(self, quaternion: ArrayLike, q: ArrayLike, position: ArrayLike) -> None:
        """Restarts gait, reference, MPC and estimator at trunk ``position`` (world, m), with the
        IMU ``quaternion`` (w, x, y, z) and the 12 joint angles ``q`` (rad) of a robot standing
        on its four feet."""
    def step(
        self,
        state: _LowStateLike,
        command: _CommandLike,
        base: Optional[_BaseStateLike] = None,
    ) -> Tuple[
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        NDArray[np.float64],
        Optional[float],
    ]:
        """One tick from the LowState fields of ``state`` (read by attribute; SI units, motor
        order FR, FL, RR, RL x hip, thigh, calf) and ``command`` (read by attribute: vx m/s, vy
        m/s, yaw_rate rad/s, body_height m, gait name, pitch and roll offsets rad). ``base`` (read
        by attribute: position, quaternion, velocity_world, omega_body, plane_normal, plane_d)
        is required when the state source is "truth". Returns (tau N m, q rad, dq rad/s, kp,
        kd), each (12,), finite and within the torque limits, and the wall time (s) of the
        newest MPC solve finished since the previous call (None if none). Raises InputError
        naming the field for a non-finite or mis-shaped input. Releases the GIL while the tick
        runs (the inputs are copied first)."""
    def mpc_stats(self) -> dict[str, Any]:
        """``solves``, ``last_solve_time_s``, ``last_iterations``, ``qp_relaxed_count``."""
    def scheduled_swing(self) -> Tuple[bool, bool, bool, bool]:
        """Legs the estimator was told the controller swung in the last tick (leg order)."""
    def status(self) -> Status:
        """Diagnostics of the last tick (a copy; see :class:`Status`)."""
    def map_arrays(self) -> dict[str, Any]:
        """The estimator's terrain map window (see :meth:`Estimator.map_arrays`)."""


@final
class Proprioception:
    """The controller's estimation pipeline alone (contact fusion, coupled Kalman filter,
    terrain map, support plane), for replaying recorded LowState streams."""

    def __new__(
cls, config: Optional[dict[str, Any]] = None) -> Self: ...
    def reset(self, quaternion: ArrayLike, q: ArrayLike, position: ArrayLike) -> None:
        """Restarts at trunk ``position`` (world, m), standing on four feet."""
    def step(
        self,
        quaternion: ArrayLike,
        gyroscope: ArrayLike,
        accelerometer: ArrayLike,
        q: ArrayLike,
        dq: ArrayLike,
        foot_force: ArrayLike,
        scheduled_swing: Optional[Sequence[bool]] = None,
    ) -> Estimate:
        """One tick (``scheduled_swing``: the legs the controller swung, default none); returns
        the estimate (:class:`Estimate`)."""
    def map_arrays(self) -> dict[str, Any]:
        """The terrain map window (see :meth:`Estimator.map_arrays`)."""


# ---- simulator adapter kernels (rust/src/python/sim.rs) ------------------------------------
@final
class MotorLaw:
    """The Go1 motor law of one tick's command, applied at every physics substep: reads and
    writes MuJoCo's ``qpos``, ``qvel`` and ``ctrl`` in place, bit for bit
    ``lowlevel.motor_law``."""

    def __new__(
        cls,
        qpos_adr: Sequence[int],
        dof_adr: Sequence[int],
        actuator: Sequence[int],
        torque_limits: ArrayLike,
    ) -> Self:
        """Motor ``i`` reads ``qpos[qpos_adr[i]]``, ``qvel[dof_adr[i]]`` and drives
        ``ctrl[actuator[i]]``, clamped to ``[-torque_limits, torque_limits]`` (N m)."""
    def load(self, tau: object, q: object, dq: object, kp: object, kd: object,
             mode: object) -> bool:
        """Takes float64 (12,) fields, finite, gains >= 0, with a uint8 (12,) mode all servo;
        false (the previous command kept) for anything else."""
    def set(self, tau: ArrayLike, q: ArrayLike, dq: ArrayLike, kp: ArrayLike, kd: ArrayLike,
            servo: Sequence[bool]) -> None:
        """Takes a validated command (``servo``: per motor servo, else damping); raises
        InputError naming a non-finite field or a negative gain."""
    def apply(self, qpos: NDArray[np.float64], qvel: NDArray[np.float64],
              ctrl: NDArray[np.float64]) -> None:
        """``ctrl[actuator] = clamp(motor law at qpos[qpos_adr], qvel[dof_adr])``."""
    def bind(self, qpos: NDArray[np.float64], qvel: NDArray[np.float64],
             ctrl: NDArray[np.float64]) -> None:
        """Binds MuJoCo's ``qpos``, ``qvel`` and ``ctrl`` (distinct contiguous float64 arrays that
        keep their buffers, as MjData's do) for the methods below; InputError otherwise."""
    def apply_bound(self) -> None:
        """:meth:`apply` on the bound arrays (InputError if none are bound)."""
    def remember_state(self) -> None:
        """Remembers the bound ``qpos`` and ``qvel`` as the state ``mj_forward`` just evaluated."""
    def forget_state(self) -> None:
        """Forgets the remembered state."""
    def state_unchanged(self) -> bool:
        """Whether the bound ``qpos`` and ``qvel`` equal the remembered state bit for bit."""


@final
class SensorReadings:
    """The sensor model's deterministic part (noise scaling, IMU biases, foot-force scale and
    offset); the random draw stays with the caller's generator."""

    def __new__(cls, noise_std: ArrayLike, foot_force_scale: float,
                foot_force_offset: float) -> Self:
        """``noise_std`` (46,): gyro (3), accelerometer (3), q, dq, tau_est (12 each), foot (4)."""
    def set_imu_bias(self, bias: ArrayLike) -> None:
        """Gyro (rad/s, 3) then accelerometer (m/s^2, 3) biases of the episode."""
    def fill(self, raw: ArrayLike, applied_tau: ArrayLike, normal: NDArray[np.float64],
             offset: int = 0) -> NDArray[np.float64]:
        """A fresh (50,) buffer: quaternion, then (exact + bias) + std * normal per reading, with
        the 46 values of ``normal`` from ``offset`` on."""


@final
class ContactClassifier:
    """The robot's contacts with the terrain: the fall check's test, the feet's contact truth."""

    def __new__(cls, is_terrain: Sequence[bool], falls: Sequence[bool],
                foot_geom: Sequence[int], base_qpos_adr: int) -> Self: ...
    def contact_or_tilt_fall(self, contact_geom: NDArray[np.int32], qpos: NDArray[np.float64],
                             tilt_limit: float) -> bool:
        """A fall geom touches the terrain, or |roll| or |pitch| > ``tilt_limit`` (rad)."""
    def foot_contact(self, contact_geom: NDArray[np.int32]) -> NDArray[np.bool_]:
        """(4,) bool: each foot (FR, FL, RR, RL) touches a terrain geom."""
