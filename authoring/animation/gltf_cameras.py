"""Calibrated cameras in a glTF 2.0 file: the stereo pair as perspective cameras, and reading them back.

`authoring animate export --left L.json --right R.json` writes each calibrated `Camera` as a glTF
perspective camera on a node `camera_<eye>` at the top of the scene, so that a glTF tool (Blender, a
viewer) renders the shot the calibrated cameras saw:

- pose: the node's `matrix` is world_from_gltfcamera = world_from_cvcamera @ diag(1, -1, -1, 1). The
  calibration's camera frame is OpenCV's (x right, y down, z forward); a glTF camera looks down its -Z
  with +Y up. The world is the calibration's, the frame the animation's root pose is given in.
- intrinsics: `yfov` = 2 atan(H / 2 fy) (fy the vertical focal length in pixels, H the image height),
  `aspectRatio` = W * pixel_aspect / H, the shape the image is shown at (4/3 for a 768x288 PAL field,
  whose pixels are twice as tall as wide: pixel_aspect = fy / fx = 1/2), so that glTF's horizontal
  field of view 2 atan(aspectRatio tan(yfov / 2)) is the camera's, `znear` / `zfar` the clip range (default 0.01 m and 100 m: a hand at arm's
  length needs no more, and depth precision does not matter to a glTF importer).
- what glTF cannot say: its cameras are centred, undistorted pinholes. The camera's `extras` keep
  everything else: `image_size` [W, H], `K` (3x3, rows), `principal_point` [cx, cy], `fov_deg`
  (horizontal), `pixel_aspect` (fy / fx), `distortion` {k1, k2}, or all of OpenCV's k1 k2 p1 p2 k3 k4
  k5 k6 where any of the others is set (OpenCV's model on the normalised coordinates x / z, y / z of the
  OpenCV camera frame, before K; `authoring.geometry.projection`),
  `ndc_offset` [sx, sy] and the pixel `conventions`. The calibrated pinhole is the glTF projection with
  the offset added after the perspective divide: x_ndc += sx, y_ndc += sy, where
  sx = 2 (cx + 0.5) / W - 1 and sy = 1 - 2 (cy + 0.5) / H; pixel (u, v) = ((x_ndc + 1) W / 2 - 0.5,
  (1 - y_ndc) H / 2 - 0.5), (0, 0) being the centre of the top-left pixel.

`read_gltf_cameras` returns every camera node of a file with its world pose, perspective and extras.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import AnimationError
from authoring.geometry.camera import Camera
from authoring.model.gltf_io import read_gltf_document
from authoring.model.rotations import matrix_from_quaternion

__all__ = [
    "DEFAULT_ZFAR_M",
    "DEFAULT_ZNEAR_M",
    "CameraExport",
    "GltfCamera",
    "add_cameras",
    "camera_node_name",
    "read_gltf_cameras",
    "world_from_gltf_camera",
]

Array = NDArray[np.float64]

DEFAULT_ZNEAR_M = 0.01
DEFAULT_ZFAR_M = 100.0
GLTF_FROM_CV = np.diag([1.0, -1.0, -1.0, 1.0])  # its own inverse: flips y and z
_CONVENTIONS = (
    "metres and pixels; image origin top-left, u right, v down, (0,0) = centre of the top-left pixel; "
    "K and distortion act in the OpenCV camera frame (x right, y down, z forward) = the glTF camera frame "
    "with y and z negated; pixel u = (x_ndc + ndc_offset[0] + 1) W / 2 - 0.5, "
    "v = (1 - y_ndc - ndc_offset[1]) H / 2 - 0.5 with x_ndc, y_ndc from the glTF perspective"
)


def camera_node_name(eye: str) -> str:
    return f"camera_{eye}"


@dataclass(frozen=True, slots=True, kw_only=True)
class CameraExport:
    """Cameras to write into a glTF file: eye ("left", "right") -> camera, the clip range, and the file
    each camera was read from (recorded in its extras as `source`)."""

    cameras: Mapping[str, Camera]
    znear_m: float = DEFAULT_ZNEAR_M
    zfar_m: float = DEFAULT_ZFAR_M
    sources: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        near, far = self.znear_m, self.zfar_m
        if not (math.isfinite(near) and math.isfinite(far) and 0.0 < near < far):
            raise AnimationError(
                f"glTF cameras znear_m = {near!r}, zfar_m = {far!r}: expected 0 < znear < zfar, finite"
            )
        if not self.cameras:
            raise AnimationError("glTF cameras: no camera given (expected left and right)")


def world_from_gltf_camera(camera: Camera) -> Array:
    """(4, 4) pose of the glTF camera (looking down -Z, +Y up) in the calibration's world."""
    world_from_cv = np.eye(4)
    world_from_cv[:3, :3] = camera.R.T
    world_from_cv[:3, 3] = camera.position
    return np.asarray(world_from_cv @ GLTF_FROM_CV, dtype=float)


def _extras(camera: Camera, source: str | None) -> dict[str, Any]:
    w, h = camera.image_size
    cx, cy = camera.principal_point
    extras: dict[str, Any] = {
        "image_size": [w, h],
        "K": camera.K.tolist(),
        "principal_point": [cx, cy],
        "fov_deg": camera.fov_deg,
        "pixel_aspect": camera.pixel_aspect,
        "distortion": camera.distortion_json(),
        "ndc_offset": [2.0 * (cx + 0.5) / w - 1.0, 1.0 - 2.0 * (cy + 0.5) / h],
        "conventions": _CONVENTIONS,
    }
    if source is not None:
        extras["source"] = source
    return extras


def add_cameras(doc: dict[str, Any], export: CameraExport) -> None:
    """Append the cameras and their nodes to a glTF document, in the scene's top level."""
    nodes = doc.setdefault("nodes", [])
    taken = {node.get("name") for node in nodes}
    scenes = doc.setdefault("scenes", [{"nodes": []}])
    scene = scenes[int(doc.get("scene", 0))]
    cameras = doc.setdefault("cameras", [])
    for eye, camera in export.cameras.items():
        name = camera_node_name(eye)
        if name in taken:
            raise AnimationError(f"glTF cameras: the model already has a node named {name!r}; rename that node")
        cameras.append(
            {
                "name": eye,
                "type": "perspective",
                "perspective": {
                    "yfov": 2.0 * math.atan(camera.image_size[1] / (2.0 * camera.focal_y_px)),
                    "aspectRatio": camera.display_aspect,
                    "znear": export.znear_m,
                    "zfar": export.zfar_m,
                },
                "extras": _extras(camera, export.sources.get(eye)),
            }
        )
        matrix = world_from_gltf_camera(camera).T.reshape(-1)  # glTF matrices are column-major
        nodes.append({"name": name, "camera": len(cameras) - 1, "matrix": matrix.tolist()})
        scene.setdefault("nodes", []).append(len(nodes) - 1)


@dataclass(frozen=True, slots=True, kw_only=True)
class GltfCamera:
    """A camera node read back: its world pose (glTF camera frame), perspective and extras (radians, metres)."""

    node: str
    name: str
    world_from_camera: Array
    yfov_rad: float
    aspect_ratio: float | None
    znear_m: float
    zfar_m: float | None
    extras: Mapping[str, Any]


def _local_matrix(node: Mapping[str, Any]) -> Array:
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=float).reshape(4, 4).T
    x, y, z, w = node.get("rotation", [0.0, 0.0, 0.0, 1.0])
    local = np.eye(4)
    local[:3, :3] = matrix_from_quaternion([w, x, y, z]) * np.asarray(node.get("scale", [1.0, 1.0, 1.0]), dtype=float)
    local[:3, 3] = node.get("translation", [0.0, 0.0, 0.0])
    return local


def read_gltf_cameras(path: str | Path) -> dict[str, GltfCamera]:
    """Node name -> camera of every node of `path` (.glb / .gltf) that carries a perspective camera."""
    doc, _ = read_gltf_document(path)
    nodes: list[dict[str, Any]] = doc.get("nodes", [])
    cameras: list[dict[str, Any]] = doc.get("cameras", [])
    parent = {child: i for i, node in enumerate(nodes) for child in node.get("children", [])}

    def world(i: int) -> Array:
        local = _local_matrix(nodes[i])
        return local if i not in parent else world(parent[i]) @ local

    out: dict[str, GltfCamera] = {}
    for i, node in enumerate(nodes):
        if "camera" not in node:
            continue
        name = str(node.get("name", i))
        index = node["camera"]
        if not isinstance(index, int) or not 0 <= index < len(cameras):
            raise AnimationError(
                f"glTF {str(path)!r} node {name!r}: camera = {index!r}: expected 0..{len(cameras) - 1}"
            )
        camera = cameras[index]
        if camera.get("type") != "perspective":
            raise AnimationError(
                f"glTF {str(path)!r} camera {index}: type {camera.get('type')!r}: expected 'perspective'"
            )
        perspective = camera["perspective"]
        out[name] = GltfCamera(
            node=name,
            name=str(camera.get("name", index)),
            world_from_camera=world(i),
            yfov_rad=float(perspective["yfov"]),
            aspect_ratio=None if "aspectRatio" not in perspective else float(perspective["aspectRatio"]),
            znear_m=float(perspective["znear"]),
            zfar_m=None if "zfar" not in perspective else float(perspective["zfar"]),
            extras=camera.get("extras", {}),
        )
    return out
