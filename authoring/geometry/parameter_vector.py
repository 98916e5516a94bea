"""The calibration problem as a parameter vector, residuals and an analytic Jacobian.

The full parameter vector has 12 entries (`N_PARAMS`), in the paper's order (section 4.1) plus
distortion and the pixel aspect::

    0 fov (rad)   1 cx (px)   2 cy (px)   3..5 rotation   6..8 camera position (m)   9 k1   10 k2
    11 pixel aspect (fy / fx)

The other distortion coefficients of `Camera` (p1, p2, k3 ... k6) are not calibrated: a camera
calibrated here has them 0 (a camera imported from OpenCV keeps its own, see `authoring.geometry.opencv`).

Rotation is either the paper's Euler angles (rad; `authoring.geometry.projection` convention), used by
the paper's conjugate-gradient search and for reporting uncertainty, or a rotation vector ``w`` applied
on the left of a reference rotation, ``R = exp(w^) R0``, used by Levenberg-Marquardt because it has no
gimbal lock. Fixed parameters (principal point, distortion, pixel aspect) are masked out of the free
vector, and hold their values in ``Problem.fixed`` (`blank_params` has the square-pixel aspect 1).

Residuals are ``predicted - clicked`` pixels, flattened to (2N,) as (u0, v0, u1, v1, ...); the cost is
eq. (1) of the paper, their sum of squares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from authoring.geometry import projection as pj
from authoring.geometry.camera import Camera

__all__ = [
    "ASPECT",
    "DISPLAY_NAMES",
    "FULL_NAMES",
    "N_PARAMS",
    "TO_DISPLAY",
    "blank_params",
    "ParameterCovariance",
    "Problem",
    "RotationMode",
    "camera_from_params",
    "params_from_camera",
    "radial",
]

Array = NDArray[np.float64]
RotationMode = Literal["euler", "rotvec"]

FULL_NAMES: tuple[str, ...] = ("fov", "cx", "cy", "rx", "ry", "rz", "x", "y", "z", "k1", "k2", "aspect")
N_PARAMS = len(FULL_NAMES)
ASPECT = FULL_NAMES.index("aspect")
# The same parameters in display units (radians shown in degrees), as reports and files name them.
DISPLAY_NAMES: tuple[str, ...] = (
    "fov_deg",
    "cx_px",
    "cy_px",
    "rx_deg",
    "ry_deg",
    "rz_deg",
    "x_m",
    "y_m",
    "z_m",
    "k1",
    "k2",
    "pixel_aspect",
)
TO_DISPLAY = np.array([180.0 / math.pi, 1, 1, 180.0 / math.pi, 180.0 / math.pi, 180.0 / math.pi, 1, 1, 1, 1, 1, 1])


def blank_params(aspect: float = 1.0) -> Array:
    """A full parameter vector of zeros but for the pixel aspect (the fixed values of a new `Problem`)."""
    full = np.zeros(N_PARAMS)
    full[ASPECT] = aspect
    return full


def radial(full: Array) -> Array:
    """The distortion vector (8,) of a full parameter vector: its k1, k2, the rest 0."""
    return pj.distortion_vector(full[9:11])


@dataclass(frozen=True, slots=True, kw_only=True)
class ParameterCovariance:
    """A covariance (p, p) over named parameters (a subset of `DISPLAY_NAMES`, display units)."""

    names: tuple[str, ...]
    matrix: NDArray[np.float64]

    def indices(self) -> NDArray[np.intp]:
        """Positions of ``names`` in the full parameter vector."""
        return np.array([DISPLAY_NAMES.index(name) for name in self.names], dtype=np.intp)

    def internal(self) -> NDArray[np.float64]:
        """The matrix in internal units (radians instead of degrees)."""
        scale = 1.0 / TO_DISPLAY[self.indices()]
        return np.asarray(self.matrix * np.outer(scale, scale), dtype=float)


def params_from_camera(camera: Camera) -> Array:
    """The full Euler-mode parameter vector (`N_PARAMS`,) of a camera."""
    return np.array(
        [
            math.radians(camera.fov_deg),
            *camera.principal_point,
            *np.radians(camera.euler_deg),
            *camera.position,
            camera.k1,
            camera.k2,
            camera.pixel_aspect,
        ]
    )


def camera_from_params(full: Array, image_size: tuple[int, int]) -> Camera:
    """A camera from a full Euler-mode parameter vector (`N_PARAMS`,)."""
    return Camera(
        image_size=image_size,
        fov_deg=math.degrees(float(full[0])),
        principal_point=(float(full[1]), float(full[2])),
        euler_deg=(math.degrees(full[3]), math.degrees(full[4]), math.degrees(full[5])),
        position=(float(full[6]), float(full[7]), float(full[8])),
        k1=float(full[9]),
        k2=float(full[10]),
        pixel_aspect=float(full[ASPECT]),
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class Problem:
    """2D-3D matches, image size, which parameters are free, and the rotation parametrisation.

    ``fixed`` holds the values used for masked-out entries (and the reference rotation's Euler angles
    are irrelevant in rotvec mode: ``rotation0`` is used instead).
    """

    xyz: Array
    uv: Array
    image_size: tuple[int, int]
    free: NDArray[np.bool_]
    fixed: Array
    mode: RotationMode = "euler"
    rotation0: Array = field(default_factory=lambda: np.eye(3))

    @property
    def n_free(self) -> int:
        return int(np.count_nonzero(self.free))

    def full(self, theta: Array) -> Array:
        out = self.fixed.copy()
        out[self.free] = theta
        return out

    def rotation(self, full: Array) -> Array:
        if self.mode == "euler":
            return pj.rotation_from_euler(full[3:6])
        return np.asarray(pj.rotation_from_rotvec(full[3:6]) @ self.rotation0, dtype=float)

    def camera_points(self, full: Array) -> Array:
        """World points in this parameter vector's camera frame (N, 3)."""
        return np.asarray((self.xyz - full[6:9]) @ self.rotation(full).T, dtype=float)

    def in_front(self, theta: Array) -> bool:
        full = self.full(theta)
        return bool(np.all(self.camera_points(full)[:, 2] > 0.0)) and 0.0 < full[0] < math.pi

    def residuals(self, theta: Array) -> Array:
        full = self.full(theta)
        f = pj.focal_from_fov(float(full[0]), self.image_size[0])
        uv = pj.project_camera_points(self.camera_points(full), f, full[1:3], radial(full), float(full[ASPECT]))
        return np.asarray((uv - self.uv).reshape(-1), dtype=float)

    def residuals_and_jacobian(self, theta: Array) -> tuple[Array, Array]:
        """Residuals (2N,) and their Jacobian (2N, n_free)."""
        out = self.evaluate(theta, check=False)
        if out is None:  # evaluate refuses nothing when check is False
            raise RuntimeError("Problem.evaluate(check=False) returned None")
        return out

    def evaluate(self, theta: Array, *, check: bool = True) -> tuple[Array, Array] | None:
        """Residuals and Jacobian, or (with ``check``) None where a point is not in front of the camera
        or the field of view leaves (0, pi)."""
        full = self.full(theta)
        fov = float(full[0])
        if check and not 0.0 < fov < math.pi:
            return None
        width = self.image_size[0]
        f = pj.focal_from_fov(fov, width)
        if self.mode == "euler":
            rot, d_rot = pj.rotation_derivatives_euler(full[3:6])
        else:
            rot = self.rotation(full)
        d = self.xyz - full[6:9]
        xc = d @ rot.T
        if check and not np.all(xc[:, 2] > 0.0):
            return None
        uv, j_xyz, j_int = pj.projection_jacobians(xc, f, full[1:3], radial(full), float(full[ASPECT]))
        n = xc.shape[0]
        jac = np.empty((n, 2, N_PARAMS))
        jac[:, :, 0] = j_int[:, :, 0] * (-width / (4.0 * math.sin(fov / 2.0) ** 2))
        jac[:, :, 1:3] = j_int[:, :, 1:3]
        if self.mode == "euler":
            d_xc = (d @ d_rot.reshape(9, 3).T).reshape(n, 3, 3).transpose(0, 2, 1)  # d xc_i / d angle_k
            jac[:, :, 3:6] = j_xyz @ d_xc
        else:
            jl = pj.rotvec_left_jacobian(full[3:6])
            jac[:, :, 3:6] = j_xyz @ (-pj.skew(xc) @ jl)
        jac[:, :, 6:9] = j_xyz @ (-rot)
        jac[:, :, 9:11] = j_int[:, :, 3:5]
        jac[:, :, ASPECT] = j_int[:, :, 5]
        return np.asarray((uv - self.uv).reshape(-1), dtype=float), jac.reshape(2 * n, N_PARAMS)[:, self.free]

    def euler_full(self, theta: Array) -> Array:
        """The full parameter vector with its rotation expressed as Euler angles."""
        full = self.full(theta)
        if self.mode == "rotvec":
            full[3:6] = pj.euler_from_rotation(self.rotation(full))
        return full
