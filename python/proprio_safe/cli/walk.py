"""``proprio-safe walk``: walk the Go1 in MuJoCo with the controller; the walk machinery that
``demo`` shares (inputs checked with errors naming the argument, outputs, progress bar)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from ..jsonio import write_json
from .args import (
    UsageError,
    add_json_option,
    add_model_option,
    add_scene_option,
    command_triple,
    positive_seconds,
    sensors_preset,
)


class ProgressBar:
    """Progress of a simulated walk (the ``progress`` callback of ``run_walk``), drawn by tqdm:
    a bar with the rate and an ETA when the stream is a terminal; nothing at all when it is
    not (a redirected log gets no carriage-return frames) or with ``--quiet``."""

    def __init__(self, label: str, seconds: float, *, quiet: bool = False,
                 stream: Any = None) -> None:
        from tqdm import tqdm

        self._seconds = seconds
        # disable=None: tqdm draws only on a TTY.
        self._bar = tqdm(total=round(seconds, 3), desc=label, unit="s sim",
                         file=stream if stream is not None else sys.stderr,
                         disable=True if quiet else None, leave=True,
                         bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s simulated "
                                    "[{elapsed}<{remaining}]")

    def __call__(self, fraction: float) -> None:
        self._bar.update(round(fraction * self._seconds, 3) - self._bar.n)

    def finish(self) -> None:
        self(1.0)
        self._bar.close()


def load_walk_inputs(args: argparse.Namespace) -> tuple[Any, Any, Any, float]:
    """Scene, controller config, route and duration of ``walk``/``demo``, each checked with
    errors naming the argument."""
    from ..config import ControllerConfig, load_config
    from ..controller import Command
    from ..route import Route, load_route
    from ..sim.scene import SceneError, load_scene

    try:
        scene = load_scene(args.scene)
    except SceneError as e:
        raise UsageError("--scene", str(e)) from None
    try:
        config = load_config(args.config) if args.config else ControllerConfig()
        if args.state is not None:
            config = config.replace(state_source=args.state)
        estimator_changes = {
            k: v
            for k, v in (
                ("mode", getattr(args, "estimator", None)),
                ("map_method", getattr(args, "map_method", None)),
            )
            if v is not None
        }
        if estimator_changes:
            config = config.replace(
                estimator=dataclasses.replace(config.estimator, **estimator_changes)
            )
        if getattr(args, "cbf", None) is not None:
            config = config.replace(
                safety=dataclasses.replace(
                    config.safety, global_cbf=args.cbf, local_cbf=args.cbf
                )
            )
    except ValueError as e:
        raise UsageError("--config", str(e)) from None
    if args.model is not None and not Path(args.model).is_file():
        raise UsageError("--model", f"{args.model!r}: no such MJCF file")
    if args.route is not None:
        given = [a for a, v in (("--command", args.command), ("--gait", args.gait),
                                ("--body-height", args.body_height)) if v is not None]
        if given:
            raise UsageError(
                "--route", f"cannot be combined with {', '.join(given)} (segments set them)"
            )
        try:
            route = load_route(args.route)
        except ValueError as e:
            raise UsageError("--route", str(e)) from None
        seconds = args.seconds if args.seconds is not None else route.duration
        return scene, config, route, seconds
    vx, vy, wz = args.command if args.command is not None else (0.0, 0.0, 0.0)
    fields: dict[str, Any] = {"vx": vx, "vy": vy, "yaw_rate": wz}
    if args.gait is not None:
        fields["gait"] = args.gait
    if args.body_height is not None:
        fields["body_height"] = args.body_height
    try:
        command = Command(**fields).validate()
    except ValueError as e:
        arg = "--body-height" if "body_height" in str(e) else "--command"
        raise UsageError(arg, str(e)) from None
    seconds = args.seconds if args.seconds is not None else 10.0
    return scene, config, Route.constant(command, seconds), seconds


def load_sensors(args: argparse.Namespace) -> tuple[Any, str]:
    """The simulated sensors of ``--sensors NAME`` or ``--sensors-file FILE`` (a TOML
    ``[sensors]`` table: ``preset`` plus overrides, docs/sensors.md) and a label for the
    result; the ideal preset when neither is given."""
    from ..errors import ConfigError
    from ..sim.sensors import SensorConfig, sensor_preset

    name = getattr(args, "sensors", None)
    path = getattr(args, "sensors_file", None)
    if name is not None and path is not None:
        raise UsageError("--sensors-file", "cannot be combined with --sensors (the file's "
                         "[sensors] table names its preset)")
    if path is not None:
        if not Path(path).is_file():
            raise UsageError("--sensors-file", f"{path!r}: no such file")
        try:
            return SensorConfig.from_toml(path), str(path)
        except ConfigError as e:
            raise UsageError("--sensors-file", str(e)) from None
    name = name or "ideal"
    return sensor_preset(name), name


def summary(result: dict[str, Any]) -> str:
    """The text summary of a walk result (what ``walk`` and ``demo`` print)."""
    from ..experiments.walk import SETTLE_S

    c, v, ms = result["command"], result["mean_velocity"], result["mpc_solve_ms"]
    pos = ", ".join(f"{p:.2f}" for p in result["final_position"])
    outcome = f"FELL at {result['fell_at_s']:.2f} s" if result["fell"] else "did not fall"
    return "\n".join(
        [
            f"walk on {result['scene']}: {outcome}; {result['sim_time_s']:.2f} s simulated "
            f"(real-time factor {result['realtime_factor']:.1f}), state source "
            f"{result['state_source']}, sensors {result.get('sensors', 'ideal')}",
            f"  command       vx {c['vx']:.3f} m/s  vy {c['vy']:.3f} m/s  wz {c['yaw_rate']:.3f} "
            f"rad/s  ({c['gait']}, body height {c['body_height']:.2f} m)",
            f"  mean (truth)  vx {v['vx']:.3f} m/s  vy {v['vy']:.3f} m/s  wz {v['wz']:.3f} rad/s  "
            f"(after a {SETTLE_S:g} s settle)",
            f"  base height {result['base_height_mean_m']:.3f} m above terrain; final position "
            f"({pos}) m; max |tau| {result['max_abs_torque_nm']:.1f} N m",
            f"  MPC solve ms median {ms['median']:.2f} p99 {ms['p99']:.2f} max {ms['max']:.2f}; "
            f"QP relaxed {result['qp_relaxed_count']}",
        ]
    )


def run_walk_outputs(
    args: argparse.Namespace,
    *,
    json_path: str | None,
    video_path: str | None,
    plot_path: str | None,
    progress_label: str,
    quiet: bool = False,
) -> dict[str, Any]:
    """Runs the walk described by ``args`` and writes the requested JSON, video and plot; a
    progress bar labelled ``progress_label`` on a terminal (none with ``quiet``).

    The JSON is strict; the statistics of an empty sample (a walk too short to measure) are
    ``null``."""
    from ..experiments.walk import WalkRecorder, run_walk

    for arg, path, suffix in (("--video", video_path, ".mp4"), ("--plot", plot_path, ".png")):
        if path and Path(path).suffix.lower() != suffix:
            raise UsageError(arg, f"{path!r}: expected a {suffix} file name")
    scene, config, route, seconds = load_walk_inputs(args)
    sensors, sensors_label = load_sensors(args)
    progress = ProgressBar(progress_label, seconds, quiet=quiet)
    recorder = WalkRecorder() if plot_path else None
    video = None
    if video_path:
        from ..viz.video import VideoRecorder

        video = VideoRecorder(None, video_path)
    try:
        result = run_walk(
            scene,
            route=route,
            seconds=seconds,
            config=config,
            model_path=args.model,
            seed=args.seed,
            frame_callback=video,
            frame_every=video.frame_every if video is not None else 17,
            progress=progress,
            recorder=recorder,
            sensors=sensors,
        )
    finally:
        if video is not None:
            video.close()
    progress.finish()
    result = dict(result)
    result["config"] = config.to_dict()
    result["sensors"] = sensors_label
    if args.route is not None:
        result["route"] = [
            {"duration": seg.duration, **dataclasses.asdict(seg.command)}
            for seg in route.segments
        ]
    if json_path:
        write_json(json_path, result, non_finite="null")
    if plot_path and recorder is not None:
        from ..viz.plots import plot_walk

        plot_walk(recorder.arrays(), result, plot_path, scene=scene)
    return result


def _cmd_walk(args: argparse.Namespace) -> int:
    result = run_walk_outputs(
        args, json_path=args.json, video_path=args.video, plot_path=args.plot,
        progress_label=f"walk on {args.scene}", quiet=args.quiet,
    )
    print(summary(result))
    for path in (args.json, args.video, args.plot):
        if path:
            print(f"wrote {path}")
    return 1 if result["fell"] else 0


def add_state_option(parser: argparse.ArgumentParser) -> None:
    """``--state truth|estimate``: the controller's base state source."""
    parser.add_argument("--state", choices=("truth", "estimate"), default=None,
                        help="base state source (default: the configuration's, 'estimate')")


def add_quiet_option(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress bar."""
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def register(subparsers: Any) -> None:
    """Adds ``walk`` to the top-level sub-parsers."""
    from ..controller import GAITS

    p = subparsers.add_parser("walk", help="walk the Go1 in MuJoCo with the controller")
    add_quiet_option(p)
    add_scene_option(p)
    p.add_argument("--command", type=command_triple, default=None, metavar="VX,VY,WZ",
                   help="constant command: m/s, m/s, rad/s (default 0,0,0: trot in place)")
    p.add_argument("--seconds", type=positive_seconds, default=None,
                   help="simulated time, s (default 10, or the route's duration)")
    p.add_argument("--gait", choices=GAITS, default=None, help="gait (default trot)")
    p.add_argument("--body-height", type=float, default=None,
                   help="trunk height above the support plane, m (default 0.28)")
    add_state_option(p)
    p.add_argument("--route", default=None, help="timed command route TOML (instead of --command)")
    p.add_argument("--estimator", choices=("coupled", "decoupled"), default=None,
                   help="state estimator: terrain-coupled (paper) or flat-ground (default coupled)")
    p.add_argument("--map-method", choices=("fusion", "point", "local-slope"), default=None,
                   help="terrain method whose plane the controller and the filter use "
                   "(default fusion)")
    p.add_argument("--cbf", dest="cbf", action="store_true", default=None,
                   help="global and local CBF rows on (the default)")
    p.add_argument("--no-cbf", dest="cbf", action="store_false",
                   help="global and local CBF rows off (comparison runs)")
    p.add_argument("--config", default=None, help="controller configuration TOML")
    add_model_option(p)
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    p.add_argument("--sensors", type=sensors_preset, default=None, metavar="PRESET",
                   help="simulated sensors: 'ideal' (the paper's noise, the default) or "
                   "'realistic' (a real Go1's faults, docs/sensors.md)")
    p.add_argument("--sensors-file", default=None, metavar="TOML",
                   help="simulated sensors from the [sensors] table of a TOML file (preset "
                   "plus overrides, [sensors.faults] for the fault magnitudes)")
    add_json_option(p, "the result (and config)")
    p.add_argument("--video", default=None, help="write an MP4 video (tracking camera) here")
    p.add_argument("--plot", default=None, help="write a PNG figure of the walk here")
    p.set_defaults(func=_cmd_walk)
