"""A glTF primitive's look, as trimesh reads it, turned into a `MeshData`'s colour fields.

What a mesh may carry, and what it becomes:

- no material (trimesh's `ColorVisuals` without colours): the default grey of `MeshData`;
- vertex colours (`COLOR_0`, with or without a material): `vertex_rgba` (times white without one);
- a PBR material's `baseColorFactor` (or an OBJ-style material's diffuse colour): `color_rgba`;
  a material without one is white, as glTF says;
- a `baseColorTexture` with texture coordinates (`TEXCOORD_0`): `texture_rgb` and `uv`.

Colour values are taken as the project's meshes hold them (sRGB-encoded, 0 to 1); textures are sRGB
images. What the renderer cannot draw is refused naming the file, the mesh and what it lacks: a
texture without texture coordinates, a texture larger than `MAX_TEXTURE_PX` a side.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray
from PIL import Image
from trimesh.visual.material import PBRMaterial, SimpleMaterial

from authoring.errors import ModelError
from authoring.model.graph import DEFAULT_MESH_RGBA, MeshData

__all__ = ["MAX_TEXTURE_PX", "mesh_data"]

MAX_TEXTURE_PX = 8192  # a side; every OpenGL 3.3 driver holds this (llvmpipe 16384)
_WHITE = (1.0, 1.0, 1.0, 1.0)


def _unit(values: Any) -> NDArray[np.float64]:
    """Colour values from trimesh (uint8 0-255, or floats 0-1) as floats in [0, 1]."""
    array = np.asarray(values)
    scaled = array / 255.0 if array.dtype.kind in "ui" else array.astype(np.float64)
    return np.clip(np.asarray(scaled, dtype=np.float64), 0.0, 1.0)


def _rgba(values: Any) -> tuple[float, float, float, float]:
    c = _unit(values).reshape(-1)
    alpha = float(c[3]) if len(c) > 3 else 1.0
    return (float(c[0]), float(c[1]), float(c[2]), alpha)


def _vertex_colours(colours: Any, count: int) -> NDArray[np.float64] | None:
    if colours is None:
        return None
    c = _unit(colours)
    if c.ndim != 2 or len(c) != count or c.shape[1] not in (3, 4):
        return None
    return c if c.shape[1] == 4 else np.column_stack([c, np.ones(count)])


def _image(image: Any, where: str) -> NDArray[np.uint8]:
    if not isinstance(image, Image.Image):
        raise ModelError(f"{where}: its baseColor texture is not an image trimesh could decode")
    width, height = image.size
    if max(width, height) > MAX_TEXTURE_PX:
        raise ModelError(
            f"{where}: baseColor texture {width}x{height}: expected at most {MAX_TEXTURE_PX} pixels a side"
        )
    return np.ascontiguousarray(np.asarray(image.convert("RGB"), dtype=np.uint8))


def mesh_data(geom: trimesh.Trimesh, where: str) -> MeshData:
    """The `MeshData` of one trimesh geometry read from a glTF file (`where` names file and mesh)."""
    visual = geom.visual
    count = len(geom.vertices)
    color: tuple[float, float, float, float] | None = None
    vertex_rgba = texture = None
    uv_values = getattr(visual, "uv", None)
    uv = None if uv_values is None or len(uv_values) != count else np.asarray(uv_values, dtype=np.float64)
    if isinstance(visual, trimesh.visual.TextureVisuals):
        material = visual.material
        image = None
        if isinstance(material, PBRMaterial):
            factor = material.baseColorFactor
            color = _WHITE if factor is None else _rgba(factor)
            image = material.baseColorTexture
        elif isinstance(material, SimpleMaterial):
            color, image = _rgba(material.diffuse), material.image
        if image is not None:
            if uv is None:
                raise ModelError(f"{where}: it has a baseColor texture but no texture coordinates (TEXCOORD_0) to "
                                 "sample it with")  # fmt: skip
            texture = _image(image, where)
        vertex_rgba = _vertex_colours(visual.vertex_attributes.get("color"), count)
    elif isinstance(visual, trimesh.visual.ColorVisuals) and visual.kind in ("vertex", "face"):
        vertex_rgba = _vertex_colours(visual.vertex_colors, count)  # face colours: trimesh averages them
        color = None if vertex_rgba is None else _WHITE
    return MeshData(
        vertices_m=np.asarray(geom.vertices),
        faces=np.asarray(geom.faces),
        color_rgba=DEFAULT_MESH_RGBA if color is None else color,
        uv=uv,
        vertex_rgba=vertex_rgba,
        texture_rgb=texture,
    )
