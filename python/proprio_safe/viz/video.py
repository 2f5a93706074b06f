"""MP4 video of a simulated Go1, rendered headless (set MUJOCO_GL=egl without a display).

A :class:`VideoRecorder` is a ``frame_callback`` for
:func:`~proprio_safe.experiments.walk.run_walk`: each call renders one frame of the simulator's
current state. It plays in real time: one frame every :attr:`VideoRecorder.frame_every` control
ticks, written at ``fps = 1 / (frame_every * control_dt)`` (500 Hz control, 30 fps asked:
every 17 ticks, 29.4 fps).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from types import TracebackType
from typing import Any, Optional, Union

import imageio.v2 as iio2
import mujoco
import numpy as np

from ..sim import Go1Sim

#: Tracking camera: distance from the robot's centre of mass (m), azimuth (deg, 0 = looking
#: along +x) and elevation (deg, negative = from above): from the right and behind a robot walking
#: along +x.
TRACK_DISTANCE_M = 2.2
TRACK_AZIMUTH_DEG = 60.0
TRACK_ELEVATION_DEG = -15.0
#: Control period assumed before a simulator is bound (the Go1 SDK's 500 Hz), s.
DEFAULT_CONTROL_DT = 0.002


def frames_every(fps: float, control_dt: float) -> int:
    """Control ticks between frames so that ``fps`` (1/s) is matched as closely as possible."""
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: {fps!r} (expected a finite frame rate > 0 in 1/s)")
    if not (isinstance(control_dt, (int, float)) and math.isfinite(control_dt) and control_dt > 0):
        raise ValueError(f"control_dt: {control_dt!r} (expected a finite period > 0 in s)")
    return max(1, int(round(1.0 / (fps * control_dt))))


class VideoRecorder:
    """Records frames of a :class:`~proprio_safe.sim.Go1Sim` into an MP4 file (H.264).

    Args:
        sim: the simulator to film, or None to bind to the simulator passed to the first call
            (as ``run_walk``, which builds its own simulator, does).
        path: output ``.mp4`` file; parent directories are created.
        width, height: frame size in pixels (even numbers, as H.264 in yuv420p needs).
        fps: wished frame rate, 1/s; the written rate is the real-time rate
            ``1 / (frame_every * control_dt)`` closest to it (see :attr:`fps`).
        camera: ``"track"`` (a camera following the robot's centre of mass from behind-left) or
            the name of a camera in the model.
        control_dt: control period, s, used for :attr:`frame_every` while ``sim`` is None
            (default 0.002 s); a simulator bound later must have the same period.
        antialias: multisample anti-aliasing as the model's ``offsamples`` asks; off by default
            because the software (llvmpipe) EGL renderer then takes about 1.5x longer a frame.

    Use as ``run_walk(..., frame_callback=rec, frame_every=rec.frame_every)`` or call
    :meth:`capture` yourself every ``frame_every`` ticks; :meth:`close` (or leaving the ``with``
    block) finishes the file.
    """

    def __init__(
        self,
        sim: Optional[Go1Sim],
        path: Union[str, os.PathLike[str]],
        width: int = 640,
        height: int = 360,
        fps: float = 30.0,
        camera: str = "track",
        *,
        control_dt: Optional[float] = None,
        antialias: bool = False,
    ) -> None:
        for name, value in (("width", width), ("height", height)):
            if isinstance(value, bool) or not isinstance(value, int) or value <= 0 or value % 2:
                raise ValueError(f"{name}: {value!r} (expected an even number of pixels > 0)")
        if not isinstance(camera, str) or not camera:
            raise ValueError(f"camera: {camera!r} (expected 'track' or a model camera name)")
        dt = sim.control_dt if sim is not None else (control_dt or DEFAULT_CONTROL_DT)
        if sim is not None and control_dt is not None and abs(control_dt - sim.control_dt) > 1e-12:
            raise ValueError(
                f"control_dt: {control_dt!r} differs from the simulator's {sim.control_dt!r} s"
            )
        self._control_dt = float(dt)
        self._frame_every = frames_every(fps, self._control_dt)
        self._fps = 1.0 / (self._frame_every * self._control_dt)
        self._width, self._height = width, height
        self._camera_name = camera
        self._antialias = bool(antialias)
        self._path = Path(path)
        self._sim: Optional[Go1Sim] = None
        self._renderer: Optional[mujoco.Renderer] = None
        self._camera: Union[mujoco.MjvCamera, int, None] = None
        self._writer: Any = None
        self._frames = 0
        self._closed = False
        if sim is not None:
            self._bind(sim)

    # ---- properties ---------------------------------------------------------------------------
    @property
    def path(self) -> Path:
        """The output file."""
        return self._path

    @property
    def frame_every(self) -> int:
        """Control ticks between frames (pass it as ``run_walk(frame_every=...)``)."""
        return self._frame_every

    @property
    def fps(self) -> float:
        """Frame rate written to the file, 1/s: ``1 / (frame_every * control_dt)`` (real time)."""
        return self._fps

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return self._frames

    # ---- recording ----------------------------------------------------------------------------
    def _bind(self, sim: Go1Sim) -> None:
        if abs(sim.control_dt - self._control_dt) > 1e-12:
            raise ValueError(
                f"sim.control_dt: {sim.control_dt!r} s differs from the {self._control_dt!r} s "
                "the frame spacing was chosen for"
            )
        model = sim.model
        if self._camera_name == "track":
            cam = mujoco.MjvCamera()
            cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            cam.trackbodyid = int(sim.indices.trunk_body)  # looks at the trunk's subtree CoM
            cam.distance = TRACK_DISTANCE_M
            cam.azimuth = TRACK_AZIMUTH_DEG
            cam.elevation = TRACK_ELEVATION_DEG
            self._camera = cam
        else:
            cam_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, self._camera_name)
            if cam_id < 0:
                names = [model.camera(i).name for i in range(model.ncam)]
                raise ValueError(
                    f"camera: {self._camera_name!r} is neither 'track' nor a camera of the model "
                    f"(its cameras: {names})"
                )
            self._camera = cam_id
        # The offscreen buffer is sized when the GL context is made: set what it needs, then
        # restore the model's visual settings.
        saved = (model.vis.global_.offwidth, model.vis.global_.offheight,
                 model.vis.quality.offsamples)
        model.vis.global_.offwidth = max(int(saved[0]), self._width)
        model.vis.global_.offheight = max(int(saved[1]), self._height)
        if not self._antialias:
            model.vis.quality.offsamples = 0
        try:
            self._renderer = mujoco.Renderer(model, height=self._height, width=self._width)
        finally:
            (model.vis.global_.offwidth, model.vis.global_.offheight,
             model.vis.quality.offsamples) = saved
        self._path.parent.mkdir(parents=True, exist_ok=True)
        # macro_block_size=1: keep the exact frame size (imageio would otherwise pad to 16).
        self._writer = iio2.get_writer(
            self._path, format="FFMPEG", mode="I", fps=self._fps, codec="libx264",
            pixelformat="yuv420p", macro_block_size=1, quality=7,
        )
        self._sim = sim

    def capture(self, sim: Optional[Go1Sim] = None) -> np.ndarray:
        """Renders the current state of ``sim`` (default: the bound one) and appends the frame.

        Returns the frame, (height, width, 3) uint8 RGB.
        """
        if self._closed:
            raise RuntimeError(f"VideoRecorder({self._path}): already closed")
        if self._sim is None:
            if sim is None:
                raise ValueError("sim: no simulator bound yet; pass one")
            self._bind(sim)
        elif sim is not None and sim is not self._sim:
            raise ValueError("sim: a different simulator than the one this recorder films")
        assert self._sim is not None and self._renderer is not None
        self._renderer.update_scene(self._sim.data, camera=self._camera)
        frame = self._renderer.render()
        self._writer.append_data(frame)
        self._frames += 1
        return frame

    def __call__(self, sim: Go1Sim, controller: Any = None) -> None:
        """The ``frame_callback`` of ``run_walk``: captures one frame of ``sim``."""
        self.capture(sim)

    def close(self) -> None:
        """Finishes the MP4 file and frees the renderer; calling it again does nothing."""
        if self._closed:
            return
        self._closed = True
        if self._writer is not None:
            self._writer.close()
        if self._renderer is not None:
            self._renderer.close()

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(
        self,
        exc_type: Optional[type[BaseException]],
        exc: Optional[BaseException],
        tb: Optional[TracebackType],
    ) -> None:
        self.close()
