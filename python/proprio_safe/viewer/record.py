"""``view --record``: an MP4 of what the viewer shows, rendered offscreen.

Each frame renders the model from the viewer's current camera, adds the same overlay geoms as
the window's user scene and draws the HUD text in the top-left corner, at the real-time frame
rate of the simulated time (as :class:`~proprio_safe.viz.video.VideoRecorder`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence, Union

import imageio.v2 as iio2
import mujoco
import numpy as np
from PIL import Image, ImageDraw

from .overlays import Geom, write_geoms


class ViewRecorder:
    """Writes frames of ``model`` with overlays and HUD text to an MP4 (H.264).

    Args:
        model: the simulator's model.
        path: output ``.mp4``; parent directories are created.
        fps: frame rate of the file, 1/s (frames are taken every 1/fps simulated s).
        width, height: frame size, pixels (even).
    """

    def __init__(self, model: mujoco.MjModel, path: Union[str, os.PathLike[str]], *,
                 fps: float = 30.0, width: int = 960, height: int = 540) -> None:
        if Path(path).suffix.lower() != ".mp4":
            raise ValueError(f"--record: {str(path)!r}: expected a .mp4 file name")
        saved = (model.vis.global_.offwidth, model.vis.global_.offheight)
        model.vis.global_.offwidth = max(int(saved[0]), width)
        model.vis.global_.offheight = max(int(saved[1]), height)
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width, max_geom=20000)
        finally:
            model.vis.global_.offwidth, model.vis.global_.offheight = saved
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fps = float(fps)
        self._writer = iio2.get_writer(self.path, format="FFMPEG", mode="I", fps=self.fps,
                                       codec="libx264", pixelformat="yuv420p",
                                       macro_block_size=1, quality=7)
        self.frames = 0

    def capture(self, data: mujoco.MjData, camera: mujoco.MjvCamera, geoms: Sequence[Geom],
                text: tuple[str, str]) -> np.ndarray:
        """Renders one frame (overlays ``geoms``, HUD columns ``text``), appends and returns it
        ((height, width, 3) uint8)."""
        r = self._renderer
        r.update_scene(data, camera=camera)
        write_geoms(r.scene, geoms, start=r.scene.ngeom)
        frame = r.render()
        image = Image.fromarray(frame)
        draw = ImageDraw.Draw(image)
        labels, values = text
        box = draw.multiline_textbbox((8, 8), labels)
        draw.rectangle((0, 0, box[2] + 260, box[3] + 8), fill=(0, 0, 0))
        draw.multiline_text((8, 8), labels, fill=(200, 200, 200))
        draw.multiline_text((box[2] + 16, 8), values, fill=(255, 255, 255))
        out = np.asarray(image)
        self._writer.append_data(out)
        self.frames += 1
        return out

    def close(self) -> None:
        """Finishes the file and frees the renderer."""
        self._writer.close()
        self._renderer.close()
