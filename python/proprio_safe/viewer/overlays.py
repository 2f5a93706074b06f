"""Overlay geometry of the viewer: the controller's beliefs as plain geom descriptions.

Every builder is a pure function (status / map arrays -> list of :class:`Geom`), testable without
a window; :func:`write_geoms` copies them into a MuJoCo ``MjvScene`` (the viewer's user scene or
an offscreen renderer's scene). World frame, m; the controller's estimates live in the
estimator's frame, which starts at the true pose and drifts from it.

What is drawn:

- the estimated terrain map: one flat tile per known cell at its estimated height, coloured by
  height (:func:`height_colour`); unknown cells are not drawn; cells where the hazard search
  would see a drop (paper Sec. IV-A: more than ``h_thr`` below the support plane under the
  robot) are red;
- the support plane: a translucent patch under the body (paper Sec. III-C);
- the hazard S, its projection S' and the global CBF's boundary line, the set of base positions
  P with d.(S' - P) = gamma (paper eq. global CBF), d the commanded direction;
- the estimated feet (kinematics on the estimated pose), green when the estimator decides
  contact, and the MPC's ground forces as arrows from them;
- the estimated trunk as a translucent box, beside the simulated (true) one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence, Union

import mujoco
import numpy as np

from .. import _core
from ..config import SafetyConfig

#: Numbers given as a sequence or a 1-d array.
FloatSeq = Union[Sequence[float], np.ndarray]

#: The configured defaults the overlays fall back to (h_thr colours, gamma boundary offset).
_SAFETY = SafetyConfig()

#: Geom kinds.
BOX, SPHERE, ARROW, LINE = "box", "sphere", "arrow", "line"

#: Colour map of the map heights: (fraction, r, g, b) stops (a viridis-like ramp from dark
#: violet over teal to yellow; saturated, so it stands out from the grey floor).
HEIGHT_STOPS = (
    (0.0, 0.27, 0.00, 0.33),
    (0.25, 0.23, 0.32, 0.55),
    (0.5, 0.13, 0.57, 0.55),
    (0.75, 0.37, 0.79, 0.38),
    (1.0, 0.99, 0.91, 0.14),
)
HAZARD_RGBA = (0.9, 0.05, 0.05, 0.9)
#: Smallest colour span of the map, m (a flat map is drawn in one middle colour).
MIN_HEIGHT_SPAN_M = 0.3
#: Most cells drawn; a larger map is drawn every k-th cell in each direction.
MAX_CELLS = 4000
#: Tile thickness and lift above the estimated height, m (the lift keeps it off the terrain).
TILE_THICKNESS_M = 0.004
TILE_LIFT_M = 0.01
#: Support plane patch half-sizes, m.
PLANE_HALF_M = (0.35, 0.25)
#: Arrow length per newton of MPC force, m/N, and its width, m.
FORCE_SCALE_M_PER_N = 0.004
ARROW_WIDTH_M = 0.015
#: Half length of the drawn CBF boundary line, m.
BOUNDARY_HALF_M = 0.6
#: Go1 trunk box half-sizes used for the estimated trunk, m.
TRUNK_HALF_M = (0.19, 0.047, 0.057)


@dataclass(frozen=True)
class Geom:
    """One overlay geom.

    Attributes:
        kind: ``box`` / ``sphere`` (``pos``, ``size`` half-sizes or radius, ``mat`` 3x3 row-major
            rotation) or ``arrow`` / ``line`` (from ``pos`` to ``to``, ``size[0]`` width).
        pos: centre or start, world frame, m.
        size: half-sizes (box), radius (sphere) or width (arrow, line), m.
        rgba: colour, each in [0, 1].
        mat: orientation (box, sphere), 9 row-major entries.
        to: end point (arrow, line), m.
        label: what it shows (``map``, ``hazard_cell``, ``plane``, ``hazard_s``, ...).
    """

    kind: str
    pos: tuple[float, float, float]
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    mat: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    to: Optional[tuple[float, float, float]] = None
    label: str = ""


def _t3(v: Any) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float).reshape(3)
    return float(a[0]), float(a[1]), float(a[2])


def height_colour(fraction: float) -> tuple[float, float, float]:
    """RGB of a height at ``fraction`` of the colour span (clipped to [0, 1])."""
    f = min(1.0, max(0.0, float(fraction))) if math.isfinite(fraction) else 0.5
    for (f0, *c0), (f1, *c1) in zip(HEIGHT_STOPS, HEIGHT_STOPS[1:]):
        if f <= f1:
            w = (f - f0) / (f1 - f0)
            return tuple(float(a + w * (b - a)) for a, b in zip(c0, c1))  # type: ignore
    return tuple(HEIGHT_STOPS[-1][1:])  # type: ignore


def plane_height(normal: Sequence[float], d: float, x: float, y: float) -> float:
    """Height of the plane n.p + d = 0 at (x, y), m (NaN for a vertical plane)."""
    nx, ny, nz = (float(v) for v in normal)
    return -(d + nx * x + ny * y) / nz if abs(nz) > 1e-6 else math.nan


def map_geoms(
    map_arrays: Mapping[str, Any],
    status: Optional[Mapping[str, Any]] = None,
    *,
    h_thr: float = _SAFETY.h_thr,
    alpha: float = 0.85,
) -> list[Geom]:
    """Tiles of the known map cells coloured by height; with ``status`` (for the plane under the
    robot), cells more than ``h_thr`` (m) below or above that plane are marked as hazards.

    Args:
        map_arrays: :meth:`Controller.map_arrays` (``heights`` NaN where unknown, ``known``,
            ``x0``, ``y0``, ``resolution``).
        status: :meth:`Controller.status`, or None to mark no hazards.
        h_thr: drop threshold of the hazard search, m.
        alpha: tile opacity.
    """
    heights = np.asarray(map_arrays["heights"], dtype=float)
    known = np.asarray(map_arrays["known"], dtype=bool) & np.isfinite(heights)
    rows, cols = np.nonzero(known)
    if rows.size == 0:
        return []
    stride = max(1, math.ceil(math.sqrt(rows.size / MAX_CELLS)))
    if stride > 1:
        keep = (rows % stride == 0) & (cols % stride == 0)
        rows, cols = rows[keep], cols[keep]
    res = float(map_arrays["resolution"])
    x0, y0 = float(map_arrays["x0"]), float(map_arrays["y0"])
    z = heights[rows, cols]
    lo = float(np.min(z))
    span = max(MIN_HEIGHT_SPAN_M, float(np.max(z)) - lo)
    if float(np.max(z)) - lo < MIN_HEIGHT_SPAN_M:
        lo = 0.5 * (lo + float(np.max(z))) - 0.5 * span
    ref = None
    if status is not None:
        p = status["base_position"]
        ref = plane_height(status["plane_normal"], float(status["plane_d"]), p[0], p[1])
    half = 0.5 * res * stride * 0.92
    out = []
    for r, c, h in zip(rows.tolist(), cols.tolist(), z.tolist()):
        x = x0 + (c + 0.5) * res
        y = y0 + (r + 0.5) * res
        hazard = ref is not None and math.isfinite(ref) and abs(h - ref) > h_thr
        rgba = HAZARD_RGBA if hazard else (*height_colour((h - lo) / span), alpha)
        out.append(Geom(BOX, (x, y, h + TILE_LIFT_M), (half, half, TILE_THICKNESS_M), rgba,
                        label="hazard_cell" if hazard else "map"))
    return out


def _frame_from_normal(normal: Sequence[float], yaw: float) -> tuple[float, ...]:
    """Rotation (row-major) whose z axis is ``normal`` and whose x axis is the heading ``yaw``
    projected on the plane."""
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    x = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    x = x - (x @ n) * n
    if np.linalg.norm(x) < 1e-9:
        x = np.array([1.0, 0.0, 0.0]) - n[0] * n
    x = x / np.linalg.norm(x)
    y = np.cross(n, x)
    return tuple(float(v) for v in np.column_stack([x, y, n]).ravel())


def plane_geoms(status: Mapping[str, Any]) -> list[Geom]:
    """The support plane the controller uses, as a translucent patch under its base position,
    oriented with it."""
    p = status["base_position"]
    n = status["plane_normal"]
    z = plane_height(n, float(status["plane_d"]), p[0], p[1])
    if not math.isfinite(z):
        return []
    yaw = float(status["rpy"][2])
    return [Geom(BOX, (float(p[0]), float(p[1]), z + 0.005), (*PLANE_HALF_M, 0.002),
                 (0.2, 0.5, 1.0, 0.35), mat=_frame_from_normal(n, yaw), label="plane")]


def commanded_direction(command: Any, yaw: float) -> Optional[tuple[float, float]]:
    """The world direction of the commanded velocity at heading ``yaw`` (the hazard search
    direction d), or None when the command is slower than 1 mm/s."""
    c, s = math.cos(yaw), math.sin(yaw)
    vx, vy = c * command.vx - s * command.vy, s * command.vx + c * command.vy
    norm = math.hypot(vx, vy)
    return None if norm < 1e-3 else (vx / norm, vy / norm)


def hazard_geoms(
    status: Mapping[str, Any], command: Any, gamma: float = _SAFETY.gamma
) -> list[Geom]:
    """The hazard S (red sphere), S' (orange sphere) and the global CBF boundary line through
    S' - gamma d, across d (yellow), when the controller holds a hazard."""
    hz = status.get("hazard")
    if hz is None:
        return []
    s, sp = _t3(hz["s"]), _t3(hz["s_prime"])
    out = [
        Geom(SPHERE, s, (0.04, 0.04, 0.04), (1.0, 0.0, 0.0, 1.0), label="hazard_s"),
        Geom(SPHERE, sp, (0.035, 0.035, 0.035), (1.0, 0.55, 0.0, 1.0), label="hazard_s_prime"),
    ]
    d = commanded_direction(command, float(status["rpy"][2]))
    if d is not None:
        cx, cy = sp[0] - gamma * d[0], sp[1] - gamma * d[1]
        ax, ay = -d[1] * BOUNDARY_HALF_M, d[0] * BOUNDARY_HALF_M
        z = sp[2] + 0.02
        out.append(Geom(LINE, (cx - ax, cy - ay, z), (0.02, 0.0, 0.0), (1.0, 0.9, 0.0, 1.0),
                        to=(cx + ax, cy + ay, z), label="cbf_boundary"))
    return out


def _rotation_of(status: Mapping[str, Any]) -> np.ndarray:
    roll, pitch, yaw = (float(v) for v in status["rpy"])
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def estimated_feet(status: Mapping[str, Any], q: FloatSeq) -> np.ndarray:
    """Foot positions on the estimated pose, world frame (4, 3) m: p + R foot(q) (leg order
    FR, FL, RR, RL; ``q`` the 12 measured joint angles)."""
    p = np.asarray(status["estimate_position"], dtype=float)
    r = _rotation_of(status)
    qa = np.asarray(q, dtype=float)
    return np.array([p + r @ _core.foot_position(leg, qa[3 * leg:3 * leg + 3])
                     for leg in range(4)])


def contact_force_geoms(status: Mapping[str, Any], q: FloatSeq) -> list[Geom]:
    """The estimated feet (spheres: green in estimated contact, grey in swing) and the MPC
    ground forces applied this tick as arrows from them (world frame)."""
    feet = estimated_feet(status, q)
    forces = np.asarray(status["forces"], dtype=float).reshape(4, 3)
    out = []
    for leg in range(4):
        foot = _t3(feet[leg])
        in_contact = bool(status["contact_estimate"][leg])
        rgba = (0.1, 0.9, 0.2, 0.9) if in_contact else (0.6, 0.6, 0.6, 0.6)
        out.append(Geom(SPHERE, foot, (0.03, 0.03, 0.03), rgba, label="contact"))
        f = forces[leg]
        if float(np.linalg.norm(f)) > 1.0:
            end = _t3(feet[leg] + FORCE_SCALE_M_PER_N * f)
            out.append(Geom(ARROW, foot, (ARROW_WIDTH_M, 0.0, 0.0), (0.1, 0.4, 1.0, 0.9),
                            to=end, label="force"))
    return out


def trunk_geoms(
    status: Mapping[str, Any], true_pos: Optional[FloatSeq] = None
) -> list[Geom]:
    """The estimated trunk (translucent blue box on the estimated pose) and, with ``true_pos``,
    a line from the true trunk origin to the estimated one (the estimation error)."""
    p = _t3(status["estimate_position"])
    mat = tuple(float(v) for v in _rotation_of(status).ravel())
    out = [Geom(BOX, p, TRUNK_HALF_M, (0.2, 0.4, 1.0, 0.3), mat=mat, label="trunk_estimate")]
    if true_pos is not None:
        out.append(Geom(LINE, _t3(true_pos), (0.006, 0.0, 0.0), (1.0, 0.2, 1.0, 1.0), to=p,
                        label="trunk_error"))
    return out


def all_geoms(
    status: Mapping[str, Any],
    map_arrays: Mapping[str, Any],
    command: Any,
    q: FloatSeq,
    true_pos: Optional[FloatSeq] = None,
    *,
    h_thr: float = _SAFETY.h_thr,
    gamma: float = _SAFETY.gamma,
) -> list[Geom]:
    """Every overlay of one frame: map, plane, hazard and CBF boundary, feet and forces, trunk."""
    return (map_geoms(map_arrays, status, h_thr=h_thr) + plane_geoms(status)
            + hazard_geoms(status, command, gamma) + contact_force_geoms(status, q)
            + trunk_geoms(status, true_pos))


_MJ_TYPE = {
    BOX: mujoco.mjtGeom.mjGEOM_BOX,
    SPHERE: mujoco.mjtGeom.mjGEOM_SPHERE,
    ARROW: mujoco.mjtGeom.mjGEOM_ARROW,
    LINE: mujoco.mjtGeom.mjGEOM_CAPSULE,
}


def write_geoms(scene: mujoco.MjvScene, geoms: Sequence[Geom], *, start: int = 0) -> int:
    """Writes ``geoms`` into ``scene.geoms[start:]`` (as many as fit) and sets ``scene.ngeom``;
    returns the number written."""
    n = min(len(geoms), scene.maxgeom - start)
    for i in range(n):
        g = geoms[i]
        dst = scene.geoms[start + i]
        rgba = np.asarray(g.rgba, dtype=np.float32)
        if g.to is not None:
            mujoco.mjv_initGeom(dst, _MJ_TYPE[g.kind], np.zeros(3), np.zeros(3), np.eye(3).ravel(),
                                rgba)
            mujoco.mjv_connector(dst, _MJ_TYPE[g.kind], g.size[0], np.asarray(g.pos, float),
                                 np.asarray(g.to, float))
        else:
            mujoco.mjv_initGeom(dst, _MJ_TYPE[g.kind], np.asarray(g.size, float),
                                np.asarray(g.pos, float), np.asarray(g.mat, float), rgba)
    scene.ngeom = start + n
    return n
