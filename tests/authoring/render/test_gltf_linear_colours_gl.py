"""glTF's colours are linear light: a prop trimesh wrote with known linear values renders as they say.

glTF 2.0 says baseColorFactor and COLOR_0 are linear (baseColorTexture is sRGB-encoded). Two flat
squares facing the camera, one with a baseColorFactor and one with vertex colours (values k / 255, which
trimesh's 8-bit storage keeps exactly), are rendered lit by one directional light; each square's pixel
at its centre's projection must be the sRGB encoding (the render's output) of the shading the renderer's
model gives (Lambert diffuse and a GGX lobe with Schlick's Fresnel and Smith-Schlick geometry, plus
ambient: `authoring/render/shaders/actor.frag.glsl`), computed here in numpy from the file's numbers.
Read as sRGB, as they were before, the same numbers are far from it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import trimesh
from numpy.typing import NDArray

from authoring.geometry.camera import Camera
from authoring.render.job import prepare
from authoring.render.pipeline import render_frames
from authoring.render.scene import load_scene
from tests.authoring.render.scenes import write_cameras, write_pose

pytestmark = pytest.mark.gl

EYE = (160, 96)
CAMERA_Z_M = 0.3
ROUGHNESS, INTENSITY, AMBIENT = 0.6, 0.8, 0.2
FACTOR_LINEAR = np.array([40, 120, 200]) / 255.0  # in the file: linear light
VERTEX_LINEAR = np.array([180, 30, 90]) / 255.0
CENTRES_M = ((-0.03, 0.0, 0.0), (0.03, 0.0, 0.0))
TOLERANCE = 2  # of 255: the 8-bit square-root target and the output's rounding


def _srgb(linear: NDArray[np.float64]) -> NDArray[np.float64]:
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def _linear(srgb: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(srgb <= 0.04045, srgb / 12.92, np.power((srgb + 0.055) / 1.055, 2.4))


def _shade(
    base: NDArray[np.float64], point: NDArray[np.float64], camera_at: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Linear light of a non-metal of linear colour `base` at `point` (normal +z, light from +z)."""
    n = to_light = np.array([0.0, 0.0, 1.0])
    v = (camera_at - point) / np.linalg.norm(camera_at - point)
    h = (to_light + v) / np.linalg.norm(to_light + v)
    ndl, ndv, ndh, vdh = 1.0, float(n @ v), float(n @ h), float(v @ h)
    a2 = (ROUGHNESS**2) ** 2
    distribution = a2 / (np.pi * (ndh**2 * (a2 - 1.0) + 1.0) ** 2)
    k = (ROUGHNESS + 1.0) ** 2 / 8.0
    geometry = ndv / (ndv * (1 - k) + k) * ndl / (ndl * (1 - k) + k)
    fresnel = 0.04 + 0.96 * (1.0 - vdh) ** 5
    specular = distribution * geometry * fresnel / (4.0 * ndv * ndl)
    diffuse = (1.0 - fresnel) * base / np.pi
    return np.asarray((diffuse + specular) * np.pi * INTENSITY * ndl + AMBIENT * base, dtype=float)


def _bytes(linear: NDArray[np.float64]) -> NDArray[np.uint8]:
    """RGBA bytes as trimesh takes colours (it writes them as byte / 255)."""
    return np.array([*np.round(linear * 255), 255], dtype=np.uint8)


def _square(centre: tuple[float, float, float], half_m: float = 0.02) -> trimesh.Trimesh:
    x, y, z = centre
    corners = [(x - half_m, y - half_m, z), (x + half_m, y - half_m, z), (x + half_m, y + half_m, z),
               (x - half_m, y + half_m, z)]  # fmt: skip
    return trimesh.Trimesh(vertices=corners, faces=[[0, 1, 2], [0, 2, 3]], process=False)  # faces +z


def _prop(folder: Path) -> None:
    factor = _square(CENTRES_M[0])
    factor.visual = trimesh.visual.TextureVisuals(
        material=trimesh.visual.material.PBRMaterial(baseColorFactor=_bytes(FACTOR_LINEAR))
    )
    vertex = _square(CENTRES_M[1])
    colours = np.tile(_bytes(VERTEX_LINEAR), (4, 1))
    vertex.visual = trimesh.visual.ColorVisuals(vertex, vertex_colors=colours)
    scene = trimesh.Scene()
    scene.add_geometry(factor, node_name="factor", geom_name="factor-mesh")
    scene.add_geometry(vertex, node_name="vertex", geom_name="vertex-mesh")
    (folder / "props").mkdir()
    (folder / "props" / "squares.glb").write_bytes(scene.export(file_type="glb"))
    (folder / "props" / "squares.dofs.toml").write_text('schema_version = 1\nname = "squares"\n', encoding="utf-8")


def test_factor_and_vertex_colours_shade_as_linear_light(gl_ctx: Any, tmp_path: Path) -> None:
    _prop(tmp_path)
    camera = Camera.looking_at((0.0, 0.0, CAMERA_Z_M), (0.0, 0.0, 0.0), image_size=EYE, fov_deg=40.0)
    write_cameras(tmp_path, camera, camera)
    write_pose(tmp_path / "squares.pose.json", [0.0, 0.0, 0.0])
    (tmp_path / "SCENE.toml").write_text(
        "schema_version = 1\n[output]\nfps = 50\nframes = 1\nmsaa = 1\nbackground_rgb = [0.0, 0.0, 0.0]\n"
        '[cameras]\nleft = "left.cam.json"\nright = "right.cam.json"\n'
        f'[light]\ndirection = [0.0, 0.0, 1.0]\nframe = "world"\nintensity = {INTENSITY}\nambient = {AMBIENT}\n'
        '[[actor]]\nmodel = "props/squares.glb"\npose = "squares.pose.json"\n'
        f"material = {{ roughness = {ROUGHNESS}, metallic = 0.0 }}\n",
        encoding="utf-8",
    )
    left, _ = next(render_frames(prepare(load_scene(tmp_path / "SCENE.toml")), 0, 1))
    eye = np.array([0.0, 0.0, CAMERA_Z_M])
    for centre, linear in zip(CENTRES_M, (FACTOR_LINEAR, VERTEX_LINEAR), strict=True):
        point = np.array(centre)
        u, v = np.round(camera.project(point[None])[0]).astype(int)
        got = left[v, u].astype(float)
        expected = np.round(_srgb(_shade(linear, point, eye)) * 255)
        assert np.abs(got - expected).max() <= TOLERANCE, (centre, got, expected)
        as_if_srgb = np.round(_srgb(_shade(_linear(linear), point, eye)) * 255)  # the old reading
        assert np.abs(got - as_if_srgb).max() > 20, (centre, got, as_if_srgb)
