"""Scene folders for the render tests (not a test module): cameras, props and SCENE.toml text.

Everything is small (eyes of 192x72 or 384x144, a few frames) so that the GL tests stay quick on a
loaded 2-core CI machine with llvmpipe.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from authoring.geometry.camera import Camera
from authoring.geometry.files import write_json
from authoring.model.dofs import DofTable
from authoring.model.graph import MeshData, Node, NodeGraph
from authoring.model.library import save_model
from authoring.model.model import Model
from authoring.render.meshes import srgb_to_linear


def write_cameras(folder: Path, left: Camera, right: Camera) -> None:
    write_json(folder / "left.cam.json", left.to_json(), "camera file")
    write_json(folder / "right.cam.json", right.to_json(), "camera file")


def write_sphere(folder: Path, name: str = "ball", radius_m: float = 0.005) -> Path:
    """`props/<name>.glb` with `props/<name>.dofs.toml` (a DOF table without DOFs): a rigid prop."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=radius_m)
    mesh = MeshData(
        vertices_m=np.asarray(sphere.vertices), faces=np.asarray(sphere.faces), color_rgba=(1.0, 1.0, 1.0, 1.0)
    )
    model = Model(
        name=name, graph=NodeGraph(nodes=(Node(name=name, parent=None, mesh=mesh),)), dofs=DofTable(name=name, dofs=())
    )
    (folder / "props").mkdir(parents=True, exist_ok=True)
    glb, _ = save_model(model, folder / "props" / f"{name}.glb")
    return glb


def write_pose(path: Path, position_m: NDArray[np.float64] | list[float]) -> None:
    write_json(path, {"root": {"position": [float(x) for x in position_m], "quaternion": [1.0, 0.0, 0.0, 0.0]}}, "pose")


def point_at_pixel(camera: Camera, u: float, v: float, depth_m: float) -> NDArray[np.float64]:
    """The world point `depth_m` in front of `camera` that projects (without distortion) to (u, v)."""
    cx, cy = camera.principal_point
    ray = np.array([(u - cx) / camera.focal_px, (v - cy) / camera.focal_y_px, 1.0]) * depth_m
    return np.asarray(camera.R.T @ ray + np.asarray(camera.position), dtype=float)


def coverage_centroid(image: NDArray[np.uint8]) -> NDArray[np.float64]:
    """(u, v) centroid of a white-on-black image, weighted by linear light (= coverage of an unlit white prop)."""
    weight = srgb_to_linear(image[..., 0].astype(np.float64) / 255.0)
    v, u = np.mgrid[0 : image.shape[0], 0 : image.shape[1]]
    total = weight.sum()
    return np.array([(weight * u).sum() / total, (weight * v).sum() / total])


def centroids_near(image: NDArray[np.uint8], near: NDArray[np.float64], half: int = 12) -> NDArray[np.float64]:
    """(N, 2) `coverage_centroid`s of the windows (2 * half + 1 px a side) around the pixels `near` (N, 2)."""
    found = []
    for u, v in near:
        u0, v0 = int(round(u)), int(round(v))
        window = image[max(0, v0 - half) : v0 + half + 1, max(0, u0 - half) : u0 + half + 1]
        found.append(coverage_centroid(window) + [max(0, u0 - half), max(0, v0 - half)])
    return np.array(found)


UNLIT_WHITE = '{ base_rgb = [1.0, 1.0, 1.0], shading = "unlit" }'
CAMERA_FILES = 'left = "left.cam.json"\nright = "right.cam.json"'  # the [cameras] body of `write_cameras`


def spheres_scene(folder: Path, centres: NDArray[np.float64], cameras: str = CAMERA_FILES) -> Path:
    """SCENE.toml of unlit white spheres (radius 3 mm) at `centres` (K, 3) on black, one frame at 50 fps."""
    write_sphere(folder, radius_m=0.003)
    actors = []
    for k, centre in enumerate(centres):
        write_pose(folder / f"s{k}.pose.json", centre)
        actors.append(
            f'[[actor]]\nname = "s{k}"\nmodel = "props/ball.glb"\npose = "s{k}.pose.json"\nmaterial = {UNLIT_WHITE}\n'
        )
    text = (
        "schema_version = 1\n[output]\nfps = 50\nframes = 1\nbackground_rgb = [0.0, 0.0, 0.0]\n"
        f"[cameras]\n{cameras}\n" + "".join(actors)
    )
    (folder / "SCENE.toml").write_text(text, encoding="utf-8")
    return folder / "SCENE.toml"


def sphere_scene(folder: Path, *, eye_size: tuple[int, int], cameras: str, position_m: NDArray[np.float64],
                 frames: int = 1, extra_output: str = "") -> Path:  # fmt: skip
    """SCENE.toml with one unlit white sphere prop at `position_m` on black; `cameras` is the [cameras] body."""
    write_sphere(folder)
    write_pose(folder / "ball.pose.json", position_m)
    text = f"""schema_version = 1
[output]
fps = 50
frames = {frames}
eye_size = [{eye_size[0]}, {eye_size[1]}]
background_rgb = [0.0, 0.0, 0.0]
{extra_output}
[cameras]
{cameras}
[[actor]]
model = "props/ball.glb"
pose = "ball.pose.json"
material = {UNLIT_WHITE}
"""
    path = folder / "SCENE.toml"
    path.write_text(text, encoding="utf-8")
    return path


def actor_scene(folder: Path, name: str, *, model: str, pose: str, eye_size: tuple[int, int] | None = None,
                material: str = "", skinning: str = "linear", background: str = "[0.0, 0.0, 0.0]") -> Path:  # fmt: skip
    """`<name>.toml` in `folder`: one actor (`model` at `pose`) through left/right.cam.json, one frame."""
    size = "" if eye_size is None else f"eye_size = [{eye_size[0]}, {eye_size[1]}]\n"
    look = "" if not material else f"material = {material}\n"
    text = (
        f"schema_version = 1\n[output]\nfps = 50\nframes = 1\n{size}background_rgb = {background}\n"
        f'[cameras]\nleft = "left.cam.json"\nright = "right.cam.json"\n'
        f'[[actor]]\nmodel = "{model}"\npose = "{pose}"\n{look}skinning = "{skinning}"\n'
    )
    path = folder / f"{name}.toml"
    path.write_text(text, encoding="utf-8")
    return path
