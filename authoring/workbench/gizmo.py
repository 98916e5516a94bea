"""Moving the wrist (the model's root) by mouse drags in an eye view, or by a 6-DOF device.

Drags act in the frame of the camera the person looks through, so the model follows the mouse:

- ``move``: the root slides parallel to the image plane at its depth, one image pixel of drag moving
  it by one pixel's footprint there (``depth / focal``);
- ``depth``: a vertical drag moves it along the viewing ray (drag down: towards the camera);
- ``rotate``: a horizontal drag turns it about the camera's vertical axis, a vertical drag about its
  horizontal axis (`DEG_PER_PX` degrees per pixel), like a trackball centred on the wrist;
- ``roll``: a horizontal drag turns it about the viewing axis.

`apply_six_dof` takes one reading of a 6-DOF device (SpaceMouse: translation and rotation, each axis
in [-1, 1]) over `dt_s` seconds and moves the root at `speed_m_s` / `speed_deg_s` at full
deflection, in the same camera frame (device x right, y away from the person, z up).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import ModelError
from authoring.geometry.camera import Camera
from authoring.model.model import Pose
from authoring.model.rotations import normalize_quaternion, quaternion_from_axis_angle, quaternion_multiply

__all__ = ["DEG_PER_PX", "DRAG_MODES", "DragMode", "apply_six_dof", "drag_root", "point_at_depth", "rotate_root"]

Array = NDArray[np.float64]
DragMode = Literal["move", "depth", "rotate", "roll"]
DRAG_MODES: tuple[DragMode, ...] = ("move", "depth", "rotate", "roll")
DEG_PER_PX = 0.5
MIN_DEPTH_M = 0.01


def _depth(camera: Camera, position: Array) -> float:
    return max(float(camera.depth(position)[0]), MIN_DEPTH_M)


def point_at_depth(camera: Camera, uv: tuple[float, float], depth_m: float) -> Array:
    """The world point (3,) seen at pixel `uv` at `depth_m` along the optical axis: where a dragged
    tip goal goes, keeping the depth it had in this camera."""
    ray = np.append(camera.normalised(np.array([uv], dtype=np.float64))[0], 1.0)
    return np.asarray(np.asarray(camera.position) + camera.R.T @ (ray * max(depth_m, MIN_DEPTH_M)), dtype=np.float64)


def rotate_root(pose: Pose, axis_world: ArrayLike, angle_rad: float) -> Pose:
    """The pose turned by `angle_rad` about `axis_world` through the root's position."""
    axis = np.asarray(axis_world, dtype=np.float64)
    if not np.linalg.norm(axis) > 0 or not math.isfinite(angle_rad):
        return pose
    turn = quaternion_from_axis_angle(axis / np.linalg.norm(axis), angle_rad)
    return replace(pose, quaternion_wxyz=normalize_quaternion(quaternion_multiply(turn, pose.quaternion_wxyz)))


def drag_root(camera: Camera, pose: Pose, delta_px: tuple[float, float], mode: DragMode = "move") -> Pose:
    """The pose after a drag of `delta_px` (image pixels, v down) in `camera`'s view."""
    if mode not in DRAG_MODES:
        raise ModelError(f"drag mode {mode!r}: expected one of {', '.join(DRAG_MODES)}")
    du, dv = float(delta_px[0]), float(delta_px[1])
    to_world = camera.R.T  # camera axes (x right, y down, z forward) in the world
    if mode == "move":
        step = _depth(camera, pose.position_m) / camera.focal_xy_px
        return replace(pose, position_m=pose.position_m + to_world @ np.array([du * step[0], dv * step[1], 0.0]))
    if mode == "depth":
        depth_step = _depth(camera, pose.position_m) / camera.focal_y_px
        return replace(pose, position_m=pose.position_m + to_world @ np.array([0.0, 0.0, -dv * depth_step]))
    if mode == "rotate":
        turned = rotate_root(pose, to_world @ np.array([0.0, 1.0, 0.0]), math.radians(DEG_PER_PX * du))
        return rotate_root(turned, to_world @ np.array([1.0, 0.0, 0.0]), math.radians(-DEG_PER_PX * dv))
    return rotate_root(pose, to_world @ np.array([0.0, 0.0, 1.0]), math.radians(DEG_PER_PX * du))


def apply_six_dof(
    camera: Camera, pose: Pose, translation: ArrayLike, rotation: ArrayLike, dt_s: float, *,
    speed_m_s: float = 0.1, speed_deg_s: float = 45.0,
) -> Pose:  # fmt: skip
    """The pose after one 6-DOF reading held for `dt_s` (see the module docstring)."""
    t = np.clip(np.asarray(translation, dtype=np.float64).reshape(3), -1.0, 1.0)
    r = np.clip(np.asarray(rotation, dtype=np.float64).reshape(3), -1.0, 1.0)
    if not (math.isfinite(dt_s) and dt_s >= 0):
        raise ModelError(f"6-DOF step dt = {dt_s!r} s: expected a finite time >= 0")
    to_world = camera.R.T
    # device x right, y away, z up -> camera x right, z forward, -y up
    device_to_camera = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    moved = replace(pose, position_m=pose.position_m + to_world @ (device_to_camera @ t) * speed_m_s * dt_s)
    axis_camera = device_to_camera @ r
    angle = float(np.linalg.norm(axis_camera)) * math.radians(speed_deg_s) * dt_s
    return rotate_root(moved, to_world @ axis_camera, angle) if angle > 0 else moved
