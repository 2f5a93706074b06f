"""Materials, textures and the light that make terrain renders readable.

The floor gets a 1 m grey checker; each feature kind a distinct colour with a finer, low-contrast
checker so slopes and edges are visible from any camera angle.
"""

from __future__ import annotations

from typing import Any

import mujoco

# kind -> base colour (rgb in [0, 1]).
KIND_COLOURS: dict[str, tuple[float, float, float]] = {
    "floor": (0.80, 0.82, 0.85),
    "box": (0.42, 0.58, 0.80),
    "ramp": (0.92, 0.62, 0.30),
    "stairs": (0.48, 0.72, 0.44),
    "cliff": (0.72, 0.44, 0.34),
    "rough": (0.80, 0.70, 0.50),
}

# Checker contrast per kind: rough ground is nearly plain so that shading shows its relief.
_CONTRAST = {"floor": 0.22, "rough": 0.04}
_DEFAULT_CONTRAST = 0.12

FLOOR_MATERIAL = "terrain_mat_floor"


def material_name(kind: str) -> str:
    """Name of the material used by features of ``kind``."""
    return f"terrain_mat_{kind}"


def _add_checker_material(spec: Any, kind: str, contrast: float, squares_per_m: float) -> None:
    r, g, b = KIND_COLOURS[kind]
    dark = (r * (1.0 - contrast), g * (1.0 - contrast), b * (1.0 - contrast))
    tex_name = f"terrain_tex_{kind}"
    spec.add_texture(
        name=tex_name,
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        width=256,
        height=256,
        rgb1=[r, g, b],
        rgb2=list(dark),
    )
    mat = spec.add_material(
        name=material_name(kind),
        texrepeat=[squares_per_m / 2.0, squares_per_m / 2.0],
        texuniform=True,
        reflectance=0.0,
    )
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex_name


def add_materials(spec: Any) -> None:
    """Add a sky gradient and the floor and feature-kind materials (``terrain_mat_*``)."""
    spec.add_texture(
        name="terrain_sky",
        type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
        width=512,
        height=3072,
        rgb1=[0.62, 0.74, 0.86],
        rgb2=[0.95, 0.96, 0.98],
    )
    _add_checker_material(spec, "floor", contrast=_CONTRAST["floor"], squares_per_m=1.0)
    for kind in KIND_COLOURS:
        if kind != "floor":
            contrast = _CONTRAST.get(kind, _DEFAULT_CONTRAST)
            _add_checker_material(spec, kind, contrast=contrast, squares_per_m=4.0)


def add_light(spec: Any, height: float) -> None:
    """A shadow-casting directional light (``terrain_sun``), shadows falling towards -y."""
    spec.worldbody.add_light(
        name="terrain_sun",
        type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
        pos=[0.0, 0.0, height],
        dir=[0.4, -0.6, -0.7],
        diffuse=[0.75, 0.75, 0.72],
        specular=[0.1, 0.1, 0.1],
        ambient=[0.15, 0.15, 0.15],
        castshadow=True,
    )
