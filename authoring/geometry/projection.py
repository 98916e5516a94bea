"""Vectorised pinhole projection with optional radial distortion, its derivatives, and rotations
(scipy's `Rotation`; here only what it lacks: the Euler convention's derivatives and inverse with the
gimbal-lock rule below, and the SO(3) left Jacobian).

The low-level array functions behind `Camera`, calibration and triangulation. Conventions (the same
everywhere in `authoring.geometry`):

- World points are metres, arrays of shape (N, 3). Pixels are arrays of shape (N, 2), (u, v), image
  origin at the top-left, u to the right, v down; (0, 0) is the centre of the top-left pixel (OpenCV's
  convention), so the geometric image centre is ((W - 1) / 2, (H - 1) / 2).
- The camera frame is OpenCV's: x right, y down, z forward (along the optical axis). A world point X
  maps to the camera frame as ``X_c = R @ (X - C)`` with ``R`` world-to-camera and ``C`` the camera
  position; ``t = -R @ C``.
- Euler angles ``(rx, ry, rz)`` give the camera's orientation in the world:
  ``world_from_camera = Rz(rz) @ Ry(ry) @ Rx(rx)`` (rotations about the fixed world axes x, then y,
  then z), so ``R = world_from_camera.T``. Gimbal lock is at ``ry = +-90 deg``, where rx and rz are
  no longer separate; `euler_from_rotation` then returns ``rz = 0``.
- No skew; the horizontal focal length ``fx = (W / 2) / tan(fov / 2)`` in pixels comes from the
  horizontal field of view of the paper's parametrisation, the vertical one is ``fy = fx * aspect``
  (the pixel aspect: 1 for square pixels, 1/2 for one field of a PAL frame, whose pixels are twice as
  tall as wide).
- Distortion is OpenCV's model, on normalised coordinates ``(x, y) = (X / Z, Y / Z)``, with its
  coefficients in OpenCV's order ``(k1, k2, p1, p2, k3, k4, k5, k6)`` (`DISTORTION_NAMES`; shorter
  vectors are padded with zeros): with ``r^2 = x^2 + y^2``,
  ``x_d = x (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6) + 2 p1 x y + p2 (r^2 + 2 x^2)``
  and ``y_d = y (...) / (...) + p1 (r^2 + 2 y^2) + 2 p2 x y``; then ``u = fx x_d + cx``,
  ``v = fy y_d + cy``. Brown's radial k1, k2 alone (the paper's calibration estimates those) is the
  special case with the rest zero.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

__all__ = [
    "DISTORTION_NAMES",
    "NO_DISTORTION",
    "distort_normalised",
    "distortion_jacobian",
    "distortion_vector",
    "euler_from_rotation",
    "focal_from_fov",
    "fov_from_focal",
    "project_camera_points",
    "projection_jacobians",
    "rotation_derivatives_euler",
    "rotation_from_euler",
    "rotation_from_rotvec",
    "rotvec_left_jacobian",
    "skew",
    "undistort_normalised",
]

Array = NDArray[np.float64]

DISTORTION_NAMES: tuple[str, ...] = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
NO_DISTORTION = np.zeros(len(DISTORTION_NAMES))
_UNDISTORT_ITERATIONS = 30

_EX = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
_EY = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
_EZ = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def focal_from_fov(fov_rad: float, width_px: int) -> float:
    """Focal length in pixels from the horizontal field of view (radians) and the image width."""
    return float(width_px / 2.0 / np.tan(fov_rad / 2.0))


def fov_from_focal(focal_px: float, width_px: int) -> float:
    """Horizontal field of view in radians from the focal length in pixels and the image width."""
    return float(2.0 * np.arctan(width_px / 2.0 / focal_px))


def _axis_rotations(euler_rad: Array) -> tuple[Array, Array, Array]:
    rx, ry, rz = (Rotation.from_euler(axis, angle).as_matrix() for axis, angle in zip("xyz", euler_rad, strict=True))
    return rx, ry, rz


def rotation_from_euler(euler_rad: Array) -> Array:
    """World-to-camera rotation R (3, 3) from Euler angles (3,) in radians (module convention)."""
    # scipy's lower-case "xyz" is about the fixed axes x, then y, then z: world_from_camera = Rz Ry Rx.
    return np.asarray(Rotation.from_euler("xyz", np.asarray(euler_rad, dtype=float)).as_matrix().T, dtype=float)


def rotation_derivatives_euler(euler_rad: Array) -> tuple[Array, Array]:
    """R (3, 3) and dR/d(rx, ry, rz) as an array (3, 3, 3): entry [i] is the derivative by angle i."""
    rx, ry, rz = _axis_rotations(np.asarray(euler_rad, dtype=float))
    # R = Rx^T Ry^T Rz^T and d(Ra^T)/da = -Ra^T [e_a]x.
    a = rx.T
    ab = a @ ry.T
    r = ab @ rz.T
    return r, np.stack([-a @ _EX @ ry.T @ rz.T, -ab @ _EY @ rz.T, -r @ _EZ])


def euler_from_rotation(rotation: Array) -> Array:
    """Euler angles (3,) in radians of a world-to-camera rotation; rz = 0 at gimbal lock."""
    m = np.asarray(rotation, dtype=float).T  # world_from_camera = Rz Ry Rx
    ry = float(np.arctan2(-m[2, 0], np.hypot(m[0, 0], m[1, 0])))
    if np.hypot(m[0, 0], m[1, 0]) > 1e-9:
        rx = float(np.arctan2(m[2, 1], m[2, 2]))
        rz = float(np.arctan2(m[1, 0], m[0, 0]))
    elif m[2, 0] < 0.0:  # ry = +90 deg: only rx - rz is defined
        rx, rz = float(np.arctan2(m[0, 1], m[0, 2])), 0.0
    else:  # ry = -90 deg: only rx + rz is defined
        rx, rz = float(np.arctan2(-m[0, 1], -m[0, 2])), 0.0
    return np.array([rx, ry, rz])


def skew(v: Array) -> Array:
    """Cross-product matrices: (3,) -> (3, 3), or (N, 3) -> (N, 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def rotation_from_rotvec(rotvec: Array) -> Array:
    """Rotation matrix (3, 3) of a rotation vector (3,)."""
    return np.asarray(Rotation.from_rotvec(np.asarray(rotvec, dtype=float)).as_matrix(), dtype=float)


def rotvec_left_jacobian(rotvec: Array) -> Array:
    """Left Jacobian J_l (3, 3) of SO(3): exp((w + d)^) ~ exp((J_l d)^) exp(w^) for small d."""
    w = np.asarray(rotvec, dtype=float)
    theta = float(np.linalg.norm(w))
    k = skew(w)
    if theta < 1e-6:
        return np.asarray(np.eye(3) + 0.5 * k + k @ k / 6.0, dtype=float)
    a, b = (1.0 - np.cos(theta)) / theta**2, (theta - np.sin(theta)) / theta**3
    return np.asarray(np.eye(3) + a * k + b * k @ k, dtype=float)


def distortion_vector(coefficients: ArrayLike = ()) -> Array:
    """OpenCV's distortion coefficients (any leading part of `DISTORTION_NAMES`) as the full vector (8,)."""
    given = np.asarray(coefficients, dtype=float).reshape(-1)
    if len(given) > len(DISTORTION_NAMES):
        raise ValueError(f"distortion: {len(given)} coefficients: expected at most {len(DISTORTION_NAMES)}")
    out = NO_DISTORTION.copy()
    out[: len(given)] = given
    return out


def _terms(xn: Array, dist: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
    """x, y, r^2, the rational radial factor's numerator and denominator, and the factor, per point."""
    k1, k2, _, _, k3, k4, k5, k6 = dist
    x, y = xn[:, 0], xn[:, 1]
    r2 = x * x + y * y
    num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6))
    return x, y, r2, num, den, num / den


def _distorted(x: Array, y: Array, r2: Array, radial: Array, p1: float, p2: float) -> Array:
    return np.column_stack(
        [
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        ]
    )


def distort_normalised(xn: Array, distortion: Array) -> Array:
    """Undistorted normalised coordinates (N, 2) -> distorted ones (N, 2) (module docstring's model)."""
    dist = np.asarray(distortion, dtype=float)
    if not np.any(dist):
        return np.array(xn, dtype=float)
    x, y, r2, _, _, radial = _terms(np.asarray(xn, dtype=float), dist)
    return _distorted(x, y, r2, radial, float(dist[2]), float(dist[3]))


def distortion_jacobian(xn: Array, distortion: Array) -> tuple[Array, Array, Array]:
    """Distorted coordinates (N, 2), their derivative by the undistorted ones (N, 2, 2) and by the
    coefficients (N, 2, 8), in `DISTORTION_NAMES` order."""
    dist = np.asarray(distortion, dtype=float)
    k1, k2, p1, p2, k3, k4, k5, k6 = dist
    x, y, r2, num, den, radial = _terms(np.asarray(xn, dtype=float), dist)
    n = len(x)
    xd = _distorted(x, y, r2, radial, p1, p2)
    dnum = k1 + r2 * (2.0 * k2 + 3.0 * k3 * r2)  # d num / d r2
    dden = k4 + r2 * (2.0 * k5 + 3.0 * k6 * r2)
    drad = (dnum * den - num * dden) / (den * den)  # d radial / d r2; d r2 / dx = 2x
    j_n = np.empty((n, 2, 2))
    j_n[:, 0, 0] = radial + 2.0 * x * x * drad + 2.0 * p1 * y + 6.0 * p2 * x
    j_n[:, 0, 1] = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y
    j_n[:, 1, 0] = 2.0 * x * y * drad + 2.0 * p1 * x + 2.0 * p2 * y
    j_n[:, 1, 1] = radial + 2.0 * y * y * drad + 6.0 * p1 * y + 2.0 * p2 * x
    j_d = np.zeros((n, 2, 8))
    for column, power in ((0, 1), (1, 2), (4, 3)):  # k1, k2, k3: the numerator's r^2, r^4, r^6
        j_d[:, 0, column] = x * r2**power / den
        j_d[:, 1, column] = y * r2**power / den
    for column, power in ((5, 1), (6, 2), (7, 3)):  # k4, k5, k6: the denominator's
        j_d[:, 0, column] = -x * radial * r2**power / den
        j_d[:, 1, column] = -y * radial * r2**power / den
    j_d[:, 0, 2], j_d[:, 1, 2] = 2.0 * x * y, r2 + 2.0 * y * y
    j_d[:, 0, 3], j_d[:, 1, 3] = r2 + 2.0 * x * x, 2.0 * x * y
    return xd, j_n, j_d


def project_camera_points(
    xyz_cam: Array, focal_px: float, principal_point: Array, distortion: Array = NO_DISTORTION, aspect: float = 1.0
) -> Array:
    """Camera-frame points (N, 3) -> pixels (N, 2) (``fy = focal_px * aspect``). Points at or behind z = 0
    give inf or flipped pixels: callers check depth first where that matters."""
    z = xyz_cam[:, 2:3]
    with np.errstate(divide="ignore", invalid="ignore"):
        xn = distort_normalised(xyz_cam[:, :2] / z, distortion)
    return np.asarray(xn * [focal_px, focal_px * aspect] + np.asarray(principal_point, dtype=float), dtype=float)


def projection_jacobians(
    xyz_cam: Array, focal_px: float, principal_point: Array, distortion: Array = NO_DISTORTION, aspect: float = 1.0
) -> tuple[Array, Array, Array]:
    """Pixels and their derivatives, for points in front of the camera.

    Returns ``(uv (N, 2), d_uv/d_xyz_cam (N, 2, 3), d_uv/d_intrinsics (N, 2, 6))``, the intrinsics
    being ``(focal_px, cx, cy, k1, k2, aspect)`` (the other distortion coefficients held fixed).
    """
    n = xyz_cam.shape[0]
    z = xyz_cam[:, 2]
    xn = xyz_cam[:, :2] / z[:, None]
    xd, j_dist, j_coef = distortion_jacobian(xn, np.asarray(distortion, dtype=float))
    scale = np.array([focal_px, focal_px * aspect])
    uv = xd * scale + np.asarray(principal_point, dtype=float)
    j_n = j_dist * scale[None, :, None]  # d(u, v)/d(xn, yn)
    j_p = np.zeros((n, 2, 3))  # d(xn, yn)/d(x, y, z)
    j_p[:, 0, 0] = 1.0 / z
    j_p[:, 0, 2] = -xn[:, 0] / z
    j_p[:, 1, 1] = 1.0 / z
    j_p[:, 1, 2] = -xn[:, 1] / z
    j_int = np.zeros((n, 2, 6))
    j_int[:, 0, 0] = xd[:, 0]
    j_int[:, 1, 0] = aspect * xd[:, 1]
    j_int[:, 0, 1] = 1.0
    j_int[:, 1, 2] = 1.0
    j_int[:, :, 3:5] = j_coef[:, :, 0:2] * scale[None, :, None]
    j_int[:, 1, 5] = focal_px * xd[:, 1]
    return uv, j_n @ j_p, j_int


def undistort_normalised(xd: Array, distortion: Array, iterations: int = _UNDISTORT_ITERATIONS) -> Array:
    """Invert the distortion on normalised coordinates (N, 2) by Newton's method from ``x = x_d``.

    Converges for the distortion a calibrated lens has within its image; callers that must know check
    the result by distorting it again (`distort_normalised`).
    """
    dist = np.asarray(distortion, dtype=float)
    target = np.asarray(xd, dtype=float)
    if not np.any(dist):
        return np.array(target, dtype=float)
    x = target.copy()
    for _ in range(iterations):
        value, j_n, _ = distortion_jacobian(x, dist)
        (a, b), (c, d) = j_n[:, 0].T, j_n[:, 1].T
        ex, ey = (value - target).T
        with np.errstate(divide="ignore", invalid="ignore"):
            step = np.column_stack([d * ex - b * ey, a * ey - c * ex]) / (a * d - b * c)[:, None]
        step = np.where(np.isfinite(step), step, 0.0)
        x = x - step
        if np.all(np.abs(step) < 1e-15):
            break
    return x
