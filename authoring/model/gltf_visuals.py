"""A glTF primitive's look, as trimesh reads it, turned into a `MeshData`'s colour fields.

What a mesh may carry, and what it becomes:

- no material (trimesh's `ColorVisuals` without colours): the default grey of `MeshData`;
- vertex colours (`COLOR_0`, with or without a material): `vertex_rgba` (times white without one);
- a PBR material's `baseColorFactor` (or an OBJ-style material's diffuse colour): `color_rgba`;
  a material without one is white, as glTF says;
- a `baseColorTexture` with texture coordinates (`TEXCOORD_0`): `texture_rgb` and `uv`.

glTF's baseColorFactor and COLOR_0 are linear light; `MeshData` holds sRGB-encoded colours (0 to 1, as
the project's meshes and a scene's base_rgb do), so both are converted (`authoring.model.srgb`). The
baseColorTexture is sRGB-encoded, as glTF says, and kept as it is. trimesh reads both to 8 bits; the
factor is taken from the document in full where its material's name is its own (`exact_factors`). What the renderer cannot draw is refused naming the file, the mesh and what it lacks: a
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
from authoring.model.srgb import linear_to_srgb

__all__ = ["MAX_TEXTURE_PX", "exact_factors", "mesh_data"]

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


def _encoded(linear: tuple[float, float, float, float]) -> tuple[float, float, float, float]:
    """A linear glTF factor as the sRGB-encoded colour `MeshData` holds (alpha is not light: kept)."""
    rgb = linear_to_srgb(linear[:3])
    return (float(rgb[0]), float(rgb[1]), float(rgb[2]), linear[3])


def _vertex_colours(colours: Any, count: int) -> NDArray[np.float64] | None:
    """COLOR_0 (linear) as sRGB-encoded RGBA (N, 4), or None where there are none for every vertex."""
    if colours is None:
        return None
    c = _unit(colours)
    if c.ndim != 2 or len(c) != count or c.shape[1] not in (3, 4):
        return None
    alpha = c[:, 3] if c.shape[1] == 4 else np.ones(count)
    return np.column_stack([linear_to_srgb(c[:, :3]), alpha])


def _image(image: Any, where: str) -> NDArray[np.uint8]:
    if not isinstance(image, Image.Image):
        raise ModelError(f"{where}: its baseColor texture is not an image trimesh could decode")
    width, height = image.size
    if max(width, height) > MAX_TEXTURE_PX:
        raise ModelError(
            f"{where}: baseColor texture {width}x{height}: expected at most {MAX_TEXTURE_PX} pixels a side"
        )
    return np.ascontiguousarray(np.asarray(image.convert("RGB"), dtype=np.uint8))


def exact_factors(doc: dict[str, Any]) -> dict[str, tuple[float, float, float, float]]:
    """Material name -> its baseColorFactor as the document writes it, for the names only one material has.

    trimesh keeps a factor to 8 bits, which in linear light is a step of up to 1.4 % in the darks' sRGB
    encoding; `mesh_data` takes the document's number instead where trimesh's material is that one."""
    materials = [m for m in doc.get("materials", []) if isinstance(m.get("name"), str)]
    names = [m["name"] for m in materials]
    out = {}
    for material in materials:
        factor = material.get("pbrMetallicRoughness", {}).get("baseColorFactor")
        if names.count(material["name"]) == 1 and isinstance(factor, list) and len(factor) == 4:
            if all(isinstance(c, int | float) and 0.0 <= c <= 1.0 for c in factor):
                out[material["name"]] = (float(factor[0]), float(factor[1]), float(factor[2]), float(factor[3]))
    return out


def _factor(material: PBRMaterial, exact: dict[str, tuple[float, float, float, float]]) -> tuple[float, ...] | None:
    """The material's linear factor: the document's (`exact_factors`) where it is this material's, else trimesh's."""
    factor = material.baseColorFactor
    if factor is None:
        return None
    coarse = _rgba(factor)
    given = exact.get(str(material.name))
    if given is not None and np.allclose(given, coarse, atol=0.6 / 255):  # the same material, to trimesh's 8 bits
        return given
    return coarse


def mesh_data(
    geom: trimesh.Trimesh, where: str, exact: dict[str, tuple[float, float, float, float]] | None = None
) -> MeshData:
    """The `MeshData` of one trimesh geometry read from a glTF file (`where` names file and mesh; `exact`
    the document's factors, `exact_factors`)."""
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
            factor = _factor(material, exact or {})
            color = _WHITE if factor is None else _encoded(_rgba(factor))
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
