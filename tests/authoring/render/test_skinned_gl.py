"""Skinned meshes on llvmpipe: the vertex shader's blending draws what the CPU reference computes.

The skinned tube of `tests.authoring.model.tube`, posed, is rendered through the renderer; the same
tube posed on the CPU (`authoring.model.skin.skin_vertices`) is written as a rigid prop and rendered
through the same cameras. Unlit, the two pictures agree to the pixel (linear and dual-quaternion
blending); lit, under a rigid motion of the whole model, the skinned normals shade as the rigid ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring.errors import ModelError
from authoring.geometry.camera import Camera
from authoring.model.dofs import DofTable
from authoring.model.fk import Kinematics
from authoring.model.graph import MeshData, Node, NodeGraph
from authoring.model.library import save_model
from authoring.model.model import Model
from authoring.model.rotations import rigid_transform
from authoring.model.skin import skin_matrices, skin_vertices
from authoring.render.job import prepare
from authoring.render.pipeline import render_frames
from authoring.render.scene import load_scene
from protocol.util.json_files import write_json
from tests.authoring.model.tube import tube_model
from tests.authoring.render.scenes import actor_scene, write_cameras

pytestmark = pytest.mark.gl

ROOT = {"position": [0.01, -0.02, 0.005], "quaternion": [0.9, 0.2, -0.3, 0.1]}


def _cameras(folder: Path) -> None:
    cams = [
        Camera.looking_at((0.22, 0.05 + dy, 0.08), (0.0, 0.04, 0.02), image_size=(256, 192), fov_deg=40.0)
        for dy in (-0.01, 0.01)
    ]
    write_cameras(folder, cams[0], cams[1])


def _scene(folder: Path, model_file: str, pose: str, material: str, skinning: str = "linear") -> Path:
    return actor_scene(folder, f"{Path(model_file).stem}-{skinning}", model=model_file, pose=pose, material=material,
                       skinning=skinning)  # fmt: skip


def _baked(model: Model, dofs: dict[str, float], method: str, root: dict[str, Any] | None) -> Model:
    """The tube posed on the CPU, as a rigid prop in world coordinates."""
    kin = Kinematics(model)
    mesh = model.graph.node("tube_skin").mesh
    assert mesh is not None and mesh.skin is not None
    world_from_model = None if root is None else rigid_transform(root["position"], root["quaternion"])
    world = kin.world(model.dofs.vector(dofs), world_from_model)
    points, _ = skin_vertices(
        mesh.skin, mesh.vertices_m, skin_matrices(mesh.skin, world, kin.node_names), method=method
    )  # type: ignore[arg-type]
    # texture coordinates keep the renderer from splitting the caps' edges (the skinned path keeps them smooth)
    baked = MeshData(
        vertices_m=points[0], faces=mesh.faces, color_rgba=mesh.color_rgba, uv=np.zeros((len(points[0]), 2))
    )
    return Model(
        name="baked",
        graph=NodeGraph(nodes=(Node(name="baked", parent=None, mesh=baked),)),
        dofs=DofTable(name="baked", dofs=()),
    )


def _render(scene: Path) -> tuple[np.ndarray, np.ndarray]:
    left, right = next(render_frames(prepare(load_scene(scene)), 0, 1))
    return left.astype(int), right.astype(int)


@pytest.mark.parametrize("method", ["linear", "dual-quaternion"])
def test_the_shader_blends_joints_as_the_cpu_reference(gl_ctx: Any, tmp_path: Path, method: str) -> None:
    _cameras(tmp_path)
    model = tube_model()
    dofs = {"bend_flexion": 0.9, "bend_twist": 1.2}
    save_model(model, tmp_path / "tube.glb")
    save_model(_baked(model, dofs, method, None), tmp_path / "baked.glb")
    write_json(tmp_path / "bent.pose.json", {"dofs": dofs}, "pose", error=ModelError)
    write_json(tmp_path / "still.pose.json", {}, "pose", error=ModelError)
    unlit = '{ base_rgb = [1.0, 1.0, 1.0], shading = "unlit" }'
    skinned = _render(_scene(tmp_path, "tube.glb", "bent.pose.json", unlit, method))
    reference = _render(_scene(tmp_path, "baked.glb", "still.pose.json", unlit))
    for a, b in zip(skinned, reference, strict=True):
        assert (a > 128).sum() > 2000  # the tube fills a good part of the picture
        assert np.abs(a - b).max() <= 2, f"{np.count_nonzero(np.abs(a - b) > 2)} pixels differ"
    straight = _render(_scene(tmp_path, "tube.glb", "still.pose.json", unlit, method))
    assert np.count_nonzero(np.abs(straight[0] - skinned[0]) > 64) > 500  # the bend really moved it


def test_skinned_normals_shade_as_rigid_ones_under_a_rigid_motion(gl_ctx: Any, tmp_path: Path) -> None:
    _cameras(tmp_path)
    model = tube_model(color=(0.8, 0.6, 0.5, 1.0))
    save_model(model, tmp_path / "tube.glb")
    save_model(_baked(model, {}, "linear", ROOT), tmp_path / "baked.glb")
    write_json(tmp_path / "moved.pose.json", {"root": ROOT}, "pose", error=ModelError)
    write_json(tmp_path / "still.pose.json", {}, "pose", error=ModelError)
    lit = "{ roughness = 0.5 }"
    for method in ("linear", "dual-quaternion"):
        skinned = _render(_scene(tmp_path, "tube.glb", "moved.pose.json", lit, method))
        reference = _render(_scene(tmp_path, "baked.glb", "still.pose.json", lit))
        for a, b in zip(skinned, reference, strict=True):
            shaded = a.max(axis=2) > 20
            assert shaded.sum() > 2000 and len(np.unique(a[shaded][:, 0])) > 30  # lit: many shades
            assert np.abs(a - b).max() <= 3, method
