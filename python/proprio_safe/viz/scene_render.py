"""Headless rendering of a scene's terrain to a PNG (set MUJOCO_GL=egl without a display)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Union

import imageio.v3 as iio
import mujoco
import numpy as np

from ..sim.scene import Scene

# Oblique view: looking along +y rotated 30 deg towards +x, 35 deg down.
_AZIMUTH_DEG = 60.0
_ELEVATION_DEG = -35.0
# A narrow field of view (deg) from further away keeps the perspective distortion low.
_FOVY_DEG = 30.0


def _frame_camera(scene: Scene, fovy_deg: float, aspect: float) -> mujoco.MjvCamera:
    """Free camera at the closest distance whose view contains ``scene.bounds()``.

    The terrain's corner points (bounds at z = 0 and at the highest terrain point) are projected
    into the camera frame and the distance is the smallest that keeps every one of them inside
    both the vertical (``fovy_deg``) and horizontal (``aspect`` = width / height) field of view.
    """
    xmin, xmax, ymin, ymax = scene.bounds()
    xs, ys = np.meshgrid(np.linspace(xmin, xmax, 41), np.linspace(ymin, ymax, 41))
    top = float(np.nanmax(np.nan_to_num(np.asarray(scene.height_at(xs, ys)), nan=0.0)))
    lookat = np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax), 0.5 * top])
    az, el = math.radians(_AZIMUTH_DEG), math.radians(_ELEVATION_DEG)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.array([math.sin(az), -math.cos(az), 0.0])
    up = np.cross(right, forward)
    corners = (
        np.array([[x, y, z] for x in (xmin, xmax) for y in (ymin, ymax) for z in (0.0, top)])
        - lookat
    )
    tan_v = math.tan(math.radians(fovy_deg) / 2.0)
    tan_h = tan_v * aspect
    need = (
        np.maximum(np.abs(corners @ right) / tan_h, np.abs(corners @ up) / tan_v)
        - corners @ forward
    )
    # Centre the projected corners in the image: shift the look-at point sideways and up/down
    # by their mean image offset at the current distance, then refit the distance.
    for _ in range(4):
        distance = float(need.max())
        depth = distance + corners @ forward
        off_r = 0.5 * (np.max(corners @ right / depth) + np.min(corners @ right / depth))
        off_u = 0.5 * (np.max(corners @ up / depth) + np.min(corners @ up / depth))
        shift = distance * (off_r * right + off_u * up)
        lookat = lookat + shift
        corners = corners - shift
        need = (
            np.maximum(np.abs(corners @ right) / tan_h, np.abs(corners @ up) / tan_v)
            - corners @ forward
        )
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.azimuth = _AZIMUTH_DEG
    cam.elevation = _ELEVATION_DEG
    cam.distance = 1.02 * float(need.max())
    return cam


def render_scene(
    scene: Scene, out_png: Union[str, os.PathLike], width: int = 960, height: int = 540
) -> Path:
    """Render the scene's world from an oblique camera framing ``scene.bounds()``.

    Args:
        scene: the scene to draw (terrain only, no robot).
        out_png: output file; parent directories are created.
        width, height: image size (pixels, > 0).

    Returns:
        The path of the written PNG.
    """
    if width <= 0 or height <= 0:
        raise ValueError(f"render_scene: width and height must be > 0 pixels, got {width}x{height}")
    spec = scene.world_spec()
    spec.visual.global_.offwidth = max(width, spec.visual.global_.offwidth)
    spec.visual.global_.offheight = max(height, spec.visual.global_.offheight)
    spec.visual.global_.fovy = _FOVY_DEG
    model = spec.compile()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = _frame_camera(scene, float(model.vis.global_.fovy), width / height)
    with mujoco.Renderer(model, height=height, width=width) as renderer:
        renderer.update_scene(data, camera=cam)
        image = renderer.render()
    path = Path(out_png)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)
    return path
