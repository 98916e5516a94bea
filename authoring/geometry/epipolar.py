"""Epipolar geometry of a calibrated pair: fundamental matrix, epipolar lines and distances.

A pixel in one view constrains its match in the other view to a line, the epipolar line. With radial
distortion the true locus is a curve; lines and distances here are in *undistorted* pixels (what an
undistorted pinhole with the same K would see), which `Camera.undistort_pixels` produces from clicks.
Lines are (N, 3) arrays ``(a, b, c)`` with ``a u + b v + c = 0`` and ``a^2 + b^2 = 1``, so
``a u + b v + c`` is the signed distance in pixels.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.geometry.projection import skew

__all__ = ["epipolar_distance", "epipolar_lines", "fundamental_matrix"]

Array = NDArray[np.float64]


def fundamental_matrix(from_camera: Camera, to_camera: Camera) -> Array:
    """F (3, 3) with ``x_to^T F x_from = 0`` for matching undistorted homogeneous pixels."""
    r_rel = to_camera.R @ from_camera.R.T
    t_rel = to_camera.t - r_rel @ from_camera.t
    if np.linalg.norm(t_rel) <= 1e-12 * max(1.0, float(np.linalg.norm(to_camera.t))):
        raise CalibrationError(
            f"epipolar geometry: both cameras are at {list(to_camera.position)}: a stereo pair needs two "
            "distinct camera positions"
        )
    essential = skew(t_rel) @ r_rel
    f = np.linalg.inv(to_camera.K).T @ essential @ np.linalg.inv(from_camera.K)
    return np.asarray(f / np.linalg.norm(f), dtype=float)


def _pixels(uv: ArrayLike, where: str) -> Array:
    pts = np.asarray(uv, dtype=float)
    if pts.ndim == 1:
        pts = pts.reshape(1, -1)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise CalibrationError(f"{where}: pixels of shape {pts.shape}: expected finite (N, 2)")
    return pts


def epipolar_lines(from_camera: Camera, to_camera: Camera, uv_from: ArrayLike) -> Array:
    """Epipolar lines (N, 3) in ``to_camera`` (undistorted pixels) of pixels (N, 2) clicked in ``from_camera``."""
    pts = from_camera.undistort_pixels(_pixels(uv_from, "epipolar lines"))
    hom = np.hstack([pts, np.ones((len(pts), 1))])
    lines = hom @ fundamental_matrix(from_camera, to_camera).T
    return np.asarray(lines / np.linalg.norm(lines[:, :2], axis=1, keepdims=True), dtype=float)


def epipolar_distance(from_camera: Camera, to_camera: Camera, uv_from: ArrayLike, uv_to: ArrayLike) -> Array:
    """Unsigned distance (N,) in pixels of ``uv_to`` (N, 2) from the epipolar lines of ``uv_from`` (N, 2)."""
    lines = epipolar_lines(from_camera, to_camera, uv_from)
    target = to_camera.undistort_pixels(_pixels(uv_to, "epipolar distance"))
    if len(target) != len(lines):
        raise CalibrationError(f"epipolar distance: {len(lines)} source pixels but {len(target)} targets")
    return np.asarray(np.abs(np.sum(lines[:, :2] * target, axis=1) + lines[:, 2]), dtype=float)
