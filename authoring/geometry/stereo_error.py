"""Predicted 3D error of a calibrated stereo pair at a point, before any feature is tracked.

First-order error propagation through maximum-likelihood triangulation. With ``J`` (4, 3) the
derivative of the two views' pixels by the point, the triangulated point moves by
``dX = -(J^T J)^-1 J^T d(uv)`` for a pixel perturbation ``d(uv)``. Two sources perturb the pixels:

- click noise, isotropic with standard deviation ``click_noise_px`` per coordinate:
  ``cov_click = sigma^2 (J^T J)^-1``;
- calibration error, the camera parameters' covariance ``C`` (from `Calibration.parameter_covariance`)
  moving the predicted pixels by ``G d(theta)``: ``cov_cal = H (G C G^T) H^T`` with
  ``H = (J^T J)^-1 J^T``, the two cameras independent.

The answer is a covariance (3, 3) in metres^2 and summaries: RMS 3D error, and the standard deviation
along the viewing direction (depth, from the cameras' midpoint) and across it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import CalibrationError
from authoring.geometry.camera import Camera
from authoring.geometry.parameter_vector import N_PARAMS, ParameterCovariance, Problem, params_from_camera
from authoring.geometry.triangulation import pixel_jacobian

__all__ = ["StereoErrorPrediction", "predicted_stereo_error"]

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class StereoErrorPrediction:
    """Predicted error at ``point_m``: full covariance (3, 3) m^2 and its parts and summaries."""

    point_m: Array
    click_noise_px: float
    covariance_m2: Array
    click_covariance_m2: Array
    calibration_covariance_m2: Array
    depth_direction: Array

    @property
    def rms_m(self) -> float:
        return float(math.sqrt(max(np.trace(self.covariance_m2), 0.0)))

    @property
    def click_rms_m(self) -> float:
        return float(math.sqrt(max(np.trace(self.click_covariance_m2), 0.0)))

    @property
    def calibration_rms_m(self) -> float:
        return float(math.sqrt(max(np.trace(self.calibration_covariance_m2), 0.0)))

    @property
    def depth_std_m(self) -> float:
        d = self.depth_direction
        return float(math.sqrt(max(float(d @ self.covariance_m2 @ d), 0.0)))

    @property
    def lateral_std_m(self) -> float:
        """RMS of the two directions across the viewing direction (per direction)."""
        lateral = np.trace(self.covariance_m2) - self.depth_std_m**2
        return float(math.sqrt(max(lateral, 0.0) / 2.0))

    def to_json(self) -> dict[str, object]:
        return {
            "point_m": self.point_m.tolist(),
            "click_noise_px": self.click_noise_px,
            "rms_m": self.rms_m,
            "depth_std_m": self.depth_std_m,
            "lateral_std_m": self.lateral_std_m,
            "click_rms_m": self.click_rms_m,
            "calibration_rms_m": self.calibration_rms_m,
            "covariance_m2": self.covariance_m2.tolist(),
        }


def _parameter_jacobian(camera: Camera, point: Array, cov: ParameterCovariance) -> Array:
    """d(uv)/d(theta) (2, p) for the covariance's parameters, internal units."""
    idx = cov.indices()
    free = np.zeros(N_PARAMS, dtype=bool)
    free[idx] = True
    full = params_from_camera(camera)
    problem = Problem(xyz=point[None, :], uv=np.zeros((1, 2)), image_size=camera.image_size, free=free, fixed=full)
    jac = problem.residuals_and_jacobian(full[free])[1]
    # residuals_and_jacobian orders columns by the full vector; the covariance may order names differently.
    order = np.argsort(np.argsort(idx))
    return np.asarray(jac[:, order], dtype=float)


def predicted_stereo_error(
    left: Camera,
    right: Camera,
    point_m: ArrayLike,
    *,
    click_noise_px: float = 0.5,
    left_covariance: ParameterCovariance | None = None,
    right_covariance: ParameterCovariance | None = None,
) -> StereoErrorPrediction:
    """Predicted 3D error at ``point_m`` (3,) of points clicked with ``click_noise_px`` in both views,
    plus calibration error where the cameras' parameter covariances are given."""
    point = np.asarray(point_m, dtype=float).reshape(-1)
    if point.shape != (3,) or not np.all(np.isfinite(point)):
        raise CalibrationError(f"predicted stereo error: point {point_m!r}: expected 3 finite numbers (metres)")
    if not (math.isfinite(click_noise_px) and click_noise_px >= 0):
        raise CalibrationError(f"predicted stereo error: click_noise_px = {click_noise_px!r}: expected >= 0")
    if left.depth(point)[0] <= 0 or right.depth(point)[0] <= 0:
        raise CalibrationError(f"predicted stereo error: point {point.tolist()} is behind a camera")
    j = np.concatenate([pixel_jacobian(left, point[None])[1][0], pixel_jacobian(right, point[None])[1][0]])
    jtj = j.T @ j
    if np.linalg.cond(jtj) > 1e12:
        raise CalibrationError("predicted stereo error: the two views do not constrain the point (parallel rays)")
    inv = np.linalg.inv(jtj)
    click = click_noise_px**2 * inv
    h = inv @ j.T  # (3, 4)
    pixel_cov = np.zeros((4, 4))
    for k, (camera, cov) in enumerate(((left, left_covariance), (right, right_covariance))):
        if cov is not None:
            g = _parameter_jacobian(camera, point, cov)
            pixel_cov[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = g @ cov.internal() @ g.T
    calibration = h @ pixel_cov @ h.T
    midpoint = 0.5 * (np.asarray(left.position) + np.asarray(right.position))
    direction = point - midpoint
    return StereoErrorPrediction(
        point_m=point,
        click_noise_px=float(click_noise_px),
        covariance_m2=click + calibration,
        click_covariance_m2=click,
        calibration_covariance_m2=calibration,
        depth_direction=direction / np.linalg.norm(direction),
    )
