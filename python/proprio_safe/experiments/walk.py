"""Closed-loop walks in MuJoCo: the `proprio-safe walk` experiment and its JSON result.

A walk runs :class:`~proprio_safe.controller.Controller` on :class:`~proprio_safe.sim.Go1Sim` at
the Go1's 500 Hz, following a command or a timed route, and scores the run against the
simulator's ground truth (which the controller never sees unless ``state_source="truth"``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np

from ..config import ControllerConfig
from ..controller import BaseState, Command, Controller
from ..route import Route
from ..sim import Go1Sim, SensorConfig
from ..sim.scene import Scene, load_scene
from .metrics import WalkScorer

#: Time after start before velocities are scored, s.
SETTLE_S = 2.0
#: Ticks between two scorer updates (100 Hz) and between two map snapshots (1 s).
SCORE_EVERY = 5
MAP_EVERY = 500


@dataclass
class WalkRecorder:
    """Per-tick records of a walk, decimated to ``every`` ticks (ground truth and estimates)."""

    every: int = 10
    t: list[float] = field(default_factory=list)
    base_pos: list[np.ndarray] = field(default_factory=list)
    base_rpy: list[np.ndarray] = field(default_factory=list)
    base_vel_body: list[np.ndarray] = field(default_factory=list)
    est_pos: list[np.ndarray] = field(default_factory=list)
    command: list[tuple[float, float, float]] = field(default_factory=list)
    terrain_z: list[float] = field(default_factory=list)

    def arrays(self) -> dict[str, np.ndarray]:
        """The records as numpy arrays keyed by name."""
        return {
            "t": np.asarray(self.t),
            "base_pos": np.asarray(self.base_pos).reshape(-1, 3),
            "base_rpy": np.asarray(self.base_rpy).reshape(-1, 3),
            "base_vel_body": np.asarray(self.base_vel_body).reshape(-1, 3),
            "est_pos": np.asarray(self.est_pos).reshape(-1, 3),
            "command": np.asarray(self.command).reshape(-1, 3),
            "terrain_z": np.asarray(self.terrain_z),
        }


def quat_to_rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (body to world) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rpy_of(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (ZYX) of a unit quaternion (w, x, y, z), rad."""
    r = quat_to_rotation(q)
    return np.array(
        [
            math.atan2(r[2, 1], r[2, 2]),
            -math.asin(max(-1.0, min(1.0, r[2, 0]))),
            math.atan2(r[1, 0], r[0, 0]),
        ]
    )


def scene_base_state(scene: Scene, truth: Any) -> BaseState:
    """The base state from ground truth, with the support plane taken from the scene under the
    base (used with ``state_source="truth"``)."""
    return _base_state(scene, truth.base_pos, truth.base_quat, truth.base_lin_vel_world,
                       truth.base_ang_vel_body)


def _base_state(scene: Scene, position: np.ndarray, quaternion: np.ndarray,
                velocity_world: np.ndarray, omega_body: np.ndarray) -> BaseState:
    x, y = float(position[0]), float(position[1])
    n = np.asarray(scene.normal_at(x, y), dtype=float)
    z = float(scene.height_at(x, y))
    return BaseState(
        position=np.asarray(position, dtype=float),
        quaternion=np.asarray(quaternion, dtype=float),
        velocity_world=np.asarray(velocity_world, dtype=float),
        omega_body=np.asarray(omega_body, dtype=float),
        plane_normal=n,
        plane_d=-float(n @ np.array([x, y, z])),
    )


def run_walk(
    scene: str | Scene = "flat",
    *,
    command: Optional[Command] = None,
    route: Optional[Route] = None,
    seconds: float = 20.0,
    config: Optional[ControllerConfig] = None,
    model_path: Optional[str] = None,
    seed: int = 0,
    frame_callback: Optional[Callable[[Go1Sim, Controller], None]] = None,
    frame_every: int = 17,
    progress: Optional[Callable[[float], None]] = None,
    recorder: Optional[WalkRecorder] = None,
    sensors: Optional[SensorConfig] = None,
) -> dict[str, Any]:
    """Walks the Go1 in MuJoCo and returns the `walk` JSON result.

    Args:
        scene: built-in scene name, TOML path or a :class:`Scene`.
        command: constant command (ignored when ``route`` is given); default trot in place.
        route: a timed list of commands.
        seconds: simulated duration, s.
        config: controller configuration (default: :class:`ControllerConfig`).
        model_path: another Go1 MJCF with the standard names.
        seed: seed of the sensor noise.
        frame_callback: called every ``frame_every`` ticks (video recording).
        progress: called with the fraction done, about 100 times.
        recorder: filled with decimated per-tick records when given.
        sensors: the simulated sensors (default :class:`SensorConfig`, no faults; see
            :func:`~proprio_safe.sim.sensors.sensor_preset` for ``realistic``).

    Returns:
        A dict with ``fell``, ``sim_time_s``, ``command``, ``mean_velocity`` (body-frame vx, vy
        and yaw rate from truth after a 2 s settle), ``base_height_mean_m`` (above terrain),
        ``final_position``, ``mpc_solve_ms`` {median, p99, max}, ``qp_relaxed_count``,
        ``realtime_factor``, ``max_abs_torque_nm`` and ``state_source``.
    """
    scene_obj = load_scene(scene) if not isinstance(scene, Scene) else scene
    cfg = (config or ControllerConfig()).validate()
    if route is None:
        route = Route.constant(command or Command(), seconds)
    sim = Go1Sim(scene_obj, model_path=model_path, seed=seed, sensors=sensors)
    state = sim.reset()
    controller = Controller(cfg)
    truth = sim.truth()
    use_truth = cfg.state_source == "truth"
    controller.reset(state, position=truth.base_pos)

    n_ticks = int(round(seconds / sim.control_dt))
    fell = False
    fell_at: Optional[float] = None
    wall0 = time.perf_counter()
    report_every = max(1, n_ticks // 100)
    scorer = WalkScorer(scene_obj)
    # The trunk state and the feet's contacts are sampled for scoring at SCORE_EVERY ticks
    # (100 Hz; the scorer evaluates its metrics over all samples at the end), full truth only at
    # recorded ticks; the controller on truth reads the trunk state every tick; the fall check
    # runs every tick.
    base_now = sim.base_truth()
    torques = np.zeros((n_ticks, sim.applied_torque.size))  # the peak is taken at the end
    ticks_run = 0
    for tick in range(n_ticks):
        t = tick * sim.control_dt
        cmd = route.command_at(t)
        base = _base_state(scene_obj, *base_now) if use_truth else None
        motor = controller.step(state, cmd, base)
        state = sim.step(motor)
        torques[tick] = sim.applied_torque
        ticks_run = tick + 1
        if tick % MAP_EVERY == MAP_EVERY - 1:
            scorer.maps.add(controller.map_arrays())
        if frame_callback is not None and tick % frame_every == 0:
            frame_callback(sim, controller)
        if progress is not None and tick % report_every == 0:
            progress(tick / n_ticks)
        if use_truth:
            base_now = sim.base_truth()
        if tick % SCORE_EVERY == 0:
            scorer.sample(t, *(base_now if use_truth else sim.base_truth()), sim.foot_contact(),
                          controller.status())
        if recorder is not None and tick % recorder.every == 0:
            truth = sim.truth()
            r = quat_to_rotation(truth.base_quat)
            recorder.t.append(t)
            recorder.base_pos.append(np.array(truth.base_pos))
            recorder.base_rpy.append(rpy_of(truth.base_quat))
            recorder.base_vel_body.append(r.T @ truth.base_lin_vel_world)
            recorder.est_pos.append(np.array(controller.status().estimate_position))
            recorder.command.append((cmd.vx, cmd.vy, cmd.yaw_rate))
            recorder.terrain_z.append(truth.terrain_height_under_base)
        if sim.fell():
            fell = True
            fell_at = t
            break
    wall = time.perf_counter() - wall0
    max_tau = float(np.max(np.abs(torques[:ticks_run]))) if ticks_run else 0.0
    truth = sim.truth()
    scorer.maps.add(controller.map_arrays())
    sim_time = sim.time
    solve_ms = np.asarray(controller.solve_times_ms(), dtype=float)
    status = controller.status()
    mean_v, height_mean = scorer.settled_means(SETTLE_S)
    first = route.segments[0].command if route.segments else Command()
    result: dict[str, Any] = {
        "scene": scene_obj.name,
        "fell": fell,
        "fell_at_s": fell_at,
        "sim_time_s": sim_time,
        "command": {
            "vx": first.vx,
            "vy": first.vy,
            "yaw_rate": first.yaw_rate,
            "gait": first.gait,
            "body_height": first.body_height,
        },
        "mean_velocity": {"vx": float(mean_v[0]), "vy": float(mean_v[1]), "wz": float(mean_v[2])},
        "base_height_mean_m": height_mean,
        "final_position": [float(v) for v in truth.base_pos],
        "mpc_solve_ms": {
            "median": float(np.median(solve_ms)) if solve_ms.size else math.nan,
            "p99": float(np.percentile(solve_ms, 99)) if solve_ms.size else math.nan,
            "max": float(np.max(solve_ms)) if solve_ms.size else math.nan,
            "count": int(solve_ms.size),
        },
        "mpc_active_set_solves": int(status.mpc_active_set_solves),
        "qp_relaxed_count": int(status.qp_relaxed_count),
        "realtime_factor": sim_time / wall if wall > 0 else math.nan,
        "max_abs_torque_nm": max_tau,
        "state_source": cfg.state_source,
        "estimator": {"mode": cfg.estimator.mode, "map_method": cfg.estimator.map_method},
        "torque_saturations": int(status.torque_saturations),
        "seed": seed,
        "estimation": scorer.estimation(),
        "safety": scorer.safety(status),
    }
    return result


def summarize(results: Sequence[dict[str, Any]]) -> str:
    """A one-line-per-run text table of walk results."""
    lines = [f"{'scene':14s} {'fell':5s} {'vx':>6s} {'vy':>6s} {'wz':>6s} {'h':>6s} {'rtf':>5s}"]
    for r in results:
        v = r["mean_velocity"]
        lines.append(
            f"{r['scene']:14s} {str(r['fell']):5s} {v['vx']:6.3f} {v['vy']:6.3f} {v['wz']:6.3f} "
            f"{r['base_height_mean_m']:6.3f} {r['realtime_factor']:5.1f}"
        )
    return "\n".join(lines)
