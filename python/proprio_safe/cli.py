"""The ``proprio-safe`` command line.

Each sub-command is a thin layer over a library function; results that a script may want are
written as JSON (``--json FILE``) and summarised on stdout.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import sys
from pathlib import Path
from typing import Any, Optional, Sequence

from .errors import ProprioSafeError

#: The demo: a trot at 0.4 m/s across the paper's slope course (about 8.6 m long).
DEMO_SCENE = "paper_slopes"
DEMO_COMMAND = (0.4, 0.0, 0.0)
#: Long enough to cross the whole course and stop on the flat ground beyond it, s.
DEMO_SECONDS = 25.0


class UsageError(ProprioSafeError, ValueError):
    """A command-line argument was malformed or inconsistent; the message names it."""

    def __init__(self, arg: str, message: str) -> None:
        super().__init__(f"{arg}: {message}")


def _json_safe(value: Any) -> Any:
    """``value`` with non-finite floats replaced by None, so the JSON stays strict."""
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _write_json(path: str | None, data: dict[str, Any]) -> None:
    if path:
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(_json_safe(data), indent=2, sort_keys=True, allow_nan=False)
        Path(path).write_text(text + "\n")


def _command_triple(text: str) -> tuple[float, float, float]:
    """argparse type of ``--command VX,VY,WZ`` (m/s, m/s, rad/s)."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not VX,VY,WZ (three finite numbers: m/s, m/s, rad/s)"
        )
    return values[0], values[1], values[2]


def _positive_seconds(text: str) -> float:
    """argparse type of ``--seconds`` (s, finite, > 0)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a duration > 0 in s")
    return value


class _ProgressBar:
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


def _load_walk_inputs(args: argparse.Namespace) -> tuple[Any, Any, Any, float]:
    """Scene, controller config, route and duration of ``walk``/``demo``, each checked with
    errors naming the argument."""
    from .config import ControllerConfig, load_config
    from .controller import Command
    from .experiments.route import Route, load_route
    from .sim.scene import SceneError, load_scene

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


def _summary(result: dict[str, Any]) -> str:
    from .experiments.walk import SETTLE_S

    c, v, ms = result["command"], result["mean_velocity"], result["mpc_solve_ms"]
    pos = ", ".join(f"{p:.2f}" for p in result["final_position"])
    outcome = f"FELL at {result['fell_at_s']:.2f} s" if result["fell"] else "did not fall"
    return "\n".join(
        [
            f"walk on {result['scene']}: {outcome}; {result['sim_time_s']:.2f} s simulated "
            f"(real-time factor {result['realtime_factor']:.1f}), state source "
            f"{result['state_source']}",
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


def _run_walk_outputs(
    args: argparse.Namespace,
    *,
    json_path: str | None,
    video_path: str | None,
    plot_path: str | None,
    progress_label: str,
    quiet: bool = False,
) -> dict[str, Any]:
    """Runs the walk described by ``args`` and writes the requested JSON, video and plot; a
    progress bar labelled ``progress_label`` on a terminal (none with ``quiet``)."""
    from .experiments.walk import WalkRecorder, run_walk

    for arg, path, suffix in (("--video", video_path, ".mp4"), ("--plot", plot_path, ".png")):
        if path and Path(path).suffix.lower() != suffix:
            raise UsageError(arg, f"{path!r}: expected a {suffix} file name")
    scene, config, route, seconds = _load_walk_inputs(args)
    progress = _ProgressBar(progress_label, seconds, quiet=quiet)
    recorder = WalkRecorder() if plot_path else None
    video = None
    if video_path:
        from .viz.video import VideoRecorder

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
        )
    finally:
        if video is not None:
            video.close()
    progress.finish()
    result = dict(result)
    result["config"] = config.to_dict()
    if args.route is not None:
        result["route"] = [
            {"duration": seg.duration, **dataclasses.asdict(seg.command)}
            for seg in route.segments
        ]
    _write_json(json_path, result)
    if plot_path and recorder is not None:
        from .viz.plots import plot_walk

        plot_walk(recorder.arrays(), result, plot_path, scene=scene)
    return result


def _cmd_walk(args: argparse.Namespace) -> int:
    result = _run_walk_outputs(
        args, json_path=args.json, video_path=args.video, plot_path=args.plot,
        progress_label=f"walk on {args.scene}", quiet=args.quiet,
    )
    print(_summary(result))
    for path in (args.json, args.video, args.plot):
        if path:
            print(f"wrote {path}")
    return 1 if result["fell"] else 0


def _cmd_safety_demo(args: argparse.Namespace) -> int:
    from .experiments.safety import run_safety_demo

    out = Path(args.out if args.out != "out/demo" else "out/safety_demo")
    files = run_safety_demo(out, seed=0, video=not args.no_video)
    data = json.loads(Path(files["json"]).read_text())
    for name in ("with_cbf", "without_cbf"):
        run = data[name]
        print(f"{name:12s} fell={run['fell']!s:5s} safety={json.dumps(run['safety'])}")
    print(f"safety demo files in {out}:")
    for path in files.values():
        if path is not None:
            print(f"  {path}")
    return 1 if data["with_cbf"]["fell"] else 0


def _cmd_demo(args: argparse.Namespace) -> int:
    if args.safety:
        return _cmd_safety_demo(args)
    out = Path(args.out)
    walk_args = argparse.Namespace(
        scene=DEMO_SCENE, command=DEMO_COMMAND, gait=None, body_height=None, route=None,
        config=None, model=None, seed=0, state=args.state, seconds=args.seconds,
    )
    paths = {
        "json": out / "demo.json",
        "plot": out / "demo.png",
        "video": None if args.no_video else out / "demo.mp4",
    }
    result = _run_walk_outputs(
        walk_args,
        json_path=str(paths["json"]),
        video_path=str(paths["video"]) if paths["video"] else None,
        plot_path=str(paths["plot"]),
        progress_label=f"demo on {DEMO_SCENE}",
        quiet=args.quiet,
    )
    print(_summary(result))
    print(f"demo files in {out}:")
    for path in paths.values():
        if path is not None:
            print(f"  {path}")
    return 1 if result["fell"] else 0


def _cmd_scene_list(args: argparse.Namespace) -> int:
    from .sim.scene import list_scenes, load_scene

    for name in list_scenes():
        print(f"{name:16s} {load_scene(name).description}")
    return 0


def _cmd_scene_render(args: argparse.Namespace) -> int:
    from .sim.scene import load_scene
    from .viz.scene_render import render_scene

    out = render_scene(load_scene(args.scene), args.out, width=args.width, height=args.height)
    print(f"wrote {out}")
    return 0


def _cmd_stand(args: argparse.Namespace) -> int:
    from .sim.stand import run_stand

    result = run_stand(
        scene=args.scene, seconds=args.seconds, seed=args.seed, model_path=args.model
    )
    _write_json(args.json, result)
    print(json.dumps(result, indent=2, sort_keys=True))
    return 1 if result["fell"] else 0


def version_text() -> str:
    """``proprio-safe VERSION`` and the core's build (target triple, cargo profile, features)."""
    from . import __version__
    from ._core import __build__

    features = __build__["features"] or "none"
    return (f"proprio-safe {__version__} (core {__build__['version']}, "
            f"{__build__['target']}, {__build__['profile']}, features: {features})")


class _VersionAction(argparse.Action):
    """``--version``: prints :func:`version_text` on one line (argparse's own version action
    wraps it at the terminal width) and exits 0."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS,
                 default: str = argparse.SUPPRESS, help: Optional[str] = None) -> None:
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: Optional[str] = None) -> None:
        print(version_text())
        parser.exit(0)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``proprio-safe`` (exposed for tests and docs)."""
    parser = argparse.ArgumentParser(
        prog="proprio-safe",
        description="Terrain-aware safe locomotion for the Unitree Go1 from proprioception.",
    )
    parser.add_argument("--version", action=_VersionAction,
                        help="print the version and the core's build, then exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    scene = sub.add_parser("scene", help="list or render simulation scenes")
    scene_sub = scene.add_subparsers(dest="scene_command", metavar="ACTION")
    p = scene_sub.add_parser("list", help="list the built-in scenes")
    p.set_defaults(func=_cmd_scene_list)
    p = scene_sub.add_parser("render", help="render a scene to a PNG, headless")
    p.add_argument("scene", help="built-in scene name or TOML scene file")
    p.add_argument("--out", required=True, help="output PNG file")
    p.add_argument("--width", type=int, default=960)
    p.add_argument("--height", type=int, default=540)
    p.set_defaults(func=_cmd_scene_render)

    p = sub.add_parser("stand", help="hold the standing pose with joint PD in MuJoCo")
    p.add_argument("--scene", default="flat", help="built-in scene name or TOML scene file")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--model", default=None, help="another Go1 MJCF with the standard names")
    p.add_argument("--json", default=None, help="write the result as JSON to this file")
    p.set_defaults(func=_cmd_stand)

    from .controller import GAITS

    p = sub.add_parser("walk", help="walk the Go1 in MuJoCo with the controller")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--scene", default="flat", help="built-in scene name or TOML scene file")
    p.add_argument("--command", type=_command_triple, default=None, metavar="VX,VY,WZ",
                   help="constant command: m/s, m/s, rad/s (default 0,0,0: trot in place)")
    p.add_argument("--seconds", type=_positive_seconds, default=None,
                   help="simulated time, s (default 10, or the route's duration)")
    p.add_argument("--gait", choices=GAITS, default=None, help="gait (default trot)")
    p.add_argument("--body-height", type=float, default=None,
                   help="trunk height above the support plane, m (default 0.28)")
    p.add_argument("--state", choices=("truth", "estimate"), default=None,
                   help="base state source (default: the configuration's, 'estimate')")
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
    p.add_argument("--model", default=None, help="another Go1 MJCF with the standard names")
    p.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    p.add_argument("--json", default=None, help="write the result (and config) as JSON here")
    p.add_argument("--video", default=None, help="write an MP4 video (tracking camera) here")
    p.add_argument("--plot", default=None, help="write a PNG figure of the walk here")
    p.set_defaults(func=_cmd_walk)

    p = sub.add_parser("demo", help=f"walk across {DEMO_SCENE}; write video, plot and JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--seconds", type=_positive_seconds, default=DEMO_SECONDS,
                   help=f"simulated time, s (default {DEMO_SECONDS:g})")
    p.add_argument("--state", choices=("truth", "estimate"), default=None,
                   help="base state source (default: the configuration's, 'estimate')")
    p.add_argument("--no-video", action="store_true", help="skip the MP4 (faster)")
    p.add_argument("--safety", action="store_true",
                   help="the paper's safety experiment on cliff, with and without CBFs "
                   "(default folder out/safety_demo)")
    p.set_defaults(func=_cmd_demo)
    from .experiments.cli import add_experiment_commands
    from .go1.cli import _add_go1_commands

    _add_go1_commands(sub)
    add_experiment_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the process exit code."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --help, --version and argparse's usage errors (code 2)
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    func = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return 2
    try:
        return int(func(args))
    except (ValueError, OSError) as e:
        print(f"proprio-safe: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
