"""The ``view`` loop: MuJoCo's passive viewer on a :class:`~.session.Session`.

The viewer window runs in MuJoCo's own thread and reads ``sim.data`` at every ``sync``; this loop
steps the session so that the simulated time follows the wall clock times ``speed`` (when the
machine is slower, it runs as fast as it can and the HUD shows the achieved factor), and about
``FRAME_HZ`` times a wall second refreshes the overlays (:mod:`.overlays`), the HUD
(:mod:`.hud`) and syncs. Key presses (from the window, or from a script at simulated times) are
queued by the callback and applied between ticks.
"""

from __future__ import annotations

import collections
import math
import os
import threading
import time
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import mujoco

from ..jsonio import write_json
from .camera import follow
from .hud import LoopFigures, help_text, hud_lines, hud_text
from .keys import ScriptedKey, undo_viewer_toggle
from .overlays import all_geoms, map_geoms, write_geoms
from .session import Session

#: Overlay and HUD refreshes per wall second; map tiles are rebuilt every MAP_EVERY_S simulated s.
FRAME_HZ = 20.0
MAP_EVERY_S = 0.5
#: When the loop falls behind the wall clock by more than this, it stops catching up, s.
MAX_LAG_S = 0.25


@dataclass
class ViewOptions:
    """Options of :func:`run_view`.

    Attributes:
        speed: simulated seconds per wall second (1 = real time).
        script: timed key presses, applied at their simulated times.
        seconds: end the run after this much simulated time (None: until the window closes).
        hold_s: wall seconds the window stays open, still drawn, after ``seconds``.
        json_path: write a summary of the run here when it ends (before the hold).
        record_path: MP4 of what is shown.
    """

    speed: float = 1.0
    script: Sequence[ScriptedKey] = ()
    seconds: Optional[float] = None
    hold_s: float = 0.0
    json_path: Optional[str] = None
    record_path: Optional[str] = None


class _HudPublisher:
    """Hands the newest HUD text to the window from its own thread: ``Handle.set_texts`` waits
    (without the GIL) until the window has drawn a frame, which a software renderer on a busy
    machine takes tenths of a second for; the stepping loop must not wait with it."""

    def __init__(self, handle: Any) -> None:
        self._handle = handle
        self._text: Optional[tuple[str, str]] = None
        self._sent: Optional[tuple[str, str]] = None
        self._wake = threading.Condition()
        self._stop = False
        self._thread = threading.Thread(target=self._run, name="view-hud", daemon=True)
        self._thread.start()

    def publish(self, text: tuple[str, str]) -> None:
        with self._wake:
            self._text = text
            self._wake.notify()

    def _run(self) -> None:
        while True:
            with self._wake:
                while not self._stop and self._text == self._sent:
                    self._wake.wait(0.5)
                if self._stop:
                    return
                text = self._text
            if text is None:
                continue
            if not self._handle.is_running():  # set_texts on a closed window would spin forever
                return
            self._handle.set_texts([
                (mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT, *text),
                (mujoco.mjtFontScale.mjFONTSCALE_100, mujoco.mjtGridPos.mjGRID_TOPRIGHT,
                 *help_text()),
            ])
            self._sent = text

    def stop(self) -> None:
        with self._wake:
            self._stop = True
            self._wake.notify()
        self._thread.join(timeout=2.0)


def _fast_visuals(model: mujoco.MjModel) -> None:
    """Shadows off (visual settings only): a software renderer then draws a frame about twice
    as fast, which leaves the shared CPU to the simulation."""
    model.vis.quality.shadowsize = 0
    model.light_castshadow[:] = 0


class _Overlay:
    """The overlay geoms of one frame; the map tiles are cached between map refreshes."""

    def __init__(self) -> None:
        self.map_geoms: list = []
        self.map_t = -math.inf
        self.counts: dict[str, int] = {}

    def geoms(self, session: Session) -> list:
        st = session.status
        t = session.sim.time
        h_thr = session.config.safety.h_thr
        if t - self.map_t >= MAP_EVERY_S or t < self.map_t:
            self.map_geoms = map_geoms(session.controller.map_arrays(), st, h_thr=h_thr)
            self.map_t = t
        # Dynamic overlays (everything but the map) are cheap: rebuilt every frame.
        empty = {"heights": [[]], "known": [[]], "x0": 0.0, "y0": 0.0, "resolution": 1.0}
        dynamic = all_geoms(st, empty, session.teleop.command, session.state.q,
                            session.true_position(), h_thr=h_thr,
                            gamma=session.config.safety.gamma)
        out = self.map_geoms + dynamic
        self.counts = dict(collections.Counter(g.label for g in out))
        return out


def _summary(session: Session, overlay: _Overlay, frames: int, wall_s: float) -> dict[str, Any]:
    c = session.teleop.command
    st = session.status
    return {
        "scene": session.scene.name,
        "sim_time_s": session.sim.time,
        "wall_time_s": wall_s,
        "frames": frames,
        "fell": session.fell,
        "command": {"vx": c.vx, "vy": c.vy, "yaw_rate": c.yaw_rate, "gait": c.gait},
        "cbf": session.teleop.cbf,
        "paused": session.teleop.paused,
        "true_position": [float(v) for v in session.true_position()],
        "spawn": list(session.scene.spawn),
        "estimate_position": [float(v) for v in st["estimate_position"]],
        "overlay_counts": overlay.counts,
        "qp_relaxed_count": int(st["qp_relaxed_count"]),
    }


def run_view(session: Session, options: ViewOptions) -> dict[str, Any]:
    """Opens the viewer on ``session`` and runs until the window is closed, or until
    ``options.seconds`` simulated seconds plus ``options.hold_s`` wall seconds. Returns the
    summary also written to ``options.json_path``.

    Needs a display (X11, Wayland, or Xvfb); raises RuntimeError when none can be opened.
    """
    import glfw
    import mujoco.viewer

    # The viewer initialises GLFW in its own thread and, when that fails, never hands back a
    # handle: check here first, where a failure can be reported.
    reporting, glfw.ERROR_REPORTING = glfw.ERROR_REPORTING, "ignore"
    try:
        initialised = glfw.init()
    finally:
        glfw.ERROR_REPORTING = reporting
    if not initialised:
        raise RuntimeError(
            f"cannot open a window: GLFW found no display (DISPLAY={os.environ.get('DISPLAY')!r}"
            f", WAYLAND_DISPLAY={os.environ.get('WAYLAND_DISPLAY')!r}); run on a desktop or "
            "under Xvfb (xvfb-run proprio-safe view ...)")
    keys: collections.deque[int] = collections.deque()
    _fast_visuals(session.sim.model)
    recorder = None  # made before the window, so a failure leaves nothing open
    if options.record_path:
        from .record import ViewRecorder

        recorder = ViewRecorder(session.sim.model, options.record_path)
    try:
        handle = mujoco.viewer.launch_passive(
            session.sim.model, session.sim.data, key_callback=keys.append,
            show_left_ui=False, show_right_ui=False)
    except Exception as e:  # GLFW raises several types when there is no display
        if recorder is not None:
            recorder.close()
        raise RuntimeError(
            f"cannot open the viewer window ({e}); DISPLAY={os.environ.get('DISPLAY')!r}: run "
            "it on a desktop or under Xvfb (xvfb-run proprio-safe view ...)") from None
    frame_every = 1.0 / recorder.fps if recorder is not None else math.inf
    next_frame_t = 0.0
    overlay = _Overlay()
    script = list(options.script)
    hud = _HudPublisher(handle)
    with handle.lock():
        follow(handle.cam, session.sim.indices.trunk_body, yaw_deg=session.heading_deg())
    wall0 = time.perf_counter()
    anchor_wall, anchor_sim = wall0, session.sim.time
    rate_wall, rate_sim, rtf = wall0, session.sim.time, math.nan
    frames = 0
    summary: Optional[dict[str, Any]] = None
    done_wall = math.inf
    try:
        while handle.is_running():
            now = frame_start = time.perf_counter()
            if summary is not None and now - done_wall >= options.hold_s:
                break
            while keys:
                key = keys.popleft()
                groups = undo_viewer_toggle(key, handle.opt.geomgroup)
                if groups is not None:
                    with handle.lock():
                        handle.opt.geomgroup[:] = groups
                session.press(key)
            if summary is None:
                # Steps until the simulated time catches up with the wall clock (for at most one
                # frame period of wall time, so the window stays responsive).
                frame_end = now + 1.0 / FRAME_HZ
                target = anchor_sim + options.speed * (now - anchor_wall)
                if not session.running or target - session.sim.time > MAX_LAG_S * options.speed:
                    anchor_wall, anchor_sim = now, session.sim.time
                # One lock for the batch: the window thread, taking the lock to draw, would
                # starve on a lock taken and released every tick.
                with handle.lock():
                    while session.running and time.perf_counter() < frame_end:
                        t = session.sim.time
                        while script and script[0].t <= t + 1e-9:
                            session.press(script.pop(0).key)
                        if options.seconds is not None and t >= options.seconds - 1e-9:
                            break
                        wall = time.perf_counter()
                        if t >= anchor_sim + options.speed * (wall - anchor_wall):
                            break  # ahead of the wall clock: draw, then wait
                        session.step()
                # A scripted run (--seconds) also ends at a fall: nobody is there to reset.
                if options.seconds is not None and (
                        session.fell or session.sim.time >= options.seconds - 1e-9):
                    summary = _summary(session, overlay, frames, time.perf_counter() - wall0)
                    done_wall = time.perf_counter()
            session.refresh_status()
            geoms = overlay.geoms(session)
            now = time.perf_counter()
            if now - rate_wall >= 1.0:
                rtf = (session.sim.time - rate_sim) / (now - rate_wall)
                rate_wall, rate_sim = now, session.sim.time
            figures = LoopFigures(session.sim.time, rtf, options.speed, session.teleop.paused,
                                  session.teleop.cbf, session.fell, session.config.state_source)
            text = hud_text(hud_lines(session.teleop.command, session.status, figures,
                                      session.true_velocity_body()))
            with handle.lock():
                write_geoms(handle.user_scn, geoms)
            hud.publish(text)
            handle.sync()
            frames += 1
            if recorder is not None and session.sim.time >= next_frame_t:
                recorder.capture(session.sim.data, handle.cam, geoms, text)
                next_frame_t = session.sim.time + frame_every
            if summary is not None and options.json_path and frames and "written" not in summary:
                summary = _summary(session, overlay, frames, time.perf_counter() - wall0)
                write_json(options.json_path, summary)
                summary["written"] = True
            # Sleep the rest of the frame period (when the simulation is ahead, paused or done).
            rest = 1.0 / FRAME_HZ - (time.perf_counter() - frame_start)
            if rest > 0:
                time.sleep(rest)
    finally:
        hud.stop()
        if recorder is not None:
            recorder.close()
        handle.close()
    if summary is None:
        summary = _summary(session, overlay, frames, time.perf_counter() - wall0)
    summary.pop("written", None)
    return summary
