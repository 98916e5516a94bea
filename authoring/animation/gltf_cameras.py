"""Calibrated cameras in a glTF 2.0 file: the stereo pair as perspective cameras.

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

"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from authoring.errors import AnimationError
from authoring.geometry.camera import Camera

__all__ = [
    "DEFAULT_ZFAR_M",
    "DEFAULT_ZNEAR_M",
    "CameraExport",
    "add_cameras",
    "camera_node_name",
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
