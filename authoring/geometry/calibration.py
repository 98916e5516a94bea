"""Camera calibration from a known object: >= 7 clicked 2D-3D matches -> a `Camera` and its report.

Two methods minimise the paper's functional, eq. (1) (the sum of squared pixel distances between the
clicks and the projected object points):

- ``"paper"`` (section 4.1): conjugate gradient from a series of deterministic starting points on a
  sphere around the object's bounding box (see `authoring.geometry.starts`), keeping the minimum.
- ``"fast"`` (default): Hartley's normalised linear DLT as the start, refined by Levenberg-Marquardt.
  A planar object (allowed only with a fixed principal point) has no DLT; the fast path then runs LM
  from the paper's sphere of starts.

The pixel aspect (fy / fx) is fixed, at 1 (square pixels) unless ``pixel_aspect`` says otherwise (1/2
for one field of a PAL frame), or estimated with ``fit_pixel_aspect`` (then ``pixel_aspect`` is the
start of the paper's path, and the fast path starts from the DLT's fy / fx).

Both are deterministic: the same input gives bit-for-bit the same camera. The result carries the
per-point residuals, the RMS, the parameter covariance ``s^2 (J^T J)^-1`` from the Jacobian at the
minimum (``s^2`` the residual variance, ``SSR / (2N - p)``), the distinct local minima found, and
warnings, among them one when two minima fit almost equally well but put the camera in very different
poses (the clicks do not decide between them). Inputs that cannot constrain the model are refused by
`authoring.geometry.checks` before any minimisation, and after it when the Jacobian is rank deficient.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import CalibrationError
from authoring.geometry import checks
from authoring.geometry.camera import MAX_PIXEL_ASPECT, MIN_PIXEL_ASPECT, Camera
from authoring.geometry.parameter_vector import (
    ASPECT,
    DISPLAY_NAMES,
    N_PARAMS,
    TO_DISPLAY,
    ParameterCovariance,
    Problem,
    blank_params,
    camera_from_params,
)
from authoring.geometry.solvers import Fit, conjugate_gradient, levenberg_marquardt
from authoring.geometry.starts import dlt_start, sphere_starts

__all__ = ["METHODS", "Calibration", "CalibrationOptions", "LocalMinimum", "Method", "calibrate"]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]
Method = Literal["fast", "paper"]
METHODS: tuple[str, ...] = ("fast", "paper")

# Two minima are the same pose when their centres are within this fraction of the camera-object
# distance and their orientations within this angle.
SAME_POSITION_FRACTION = 0.02
SAME_ANGLE_DEG = 1.0
# A distinct minimum is "close in cost" when its RMS is within this factor of the best, or this many
# pixels: with clicks that noisy the data do not choose between the two poses.
CLOSE_RMS_FACTOR = 1.25
CLOSE_RMS_PX = 0.25
# Relative singular value of the column-scaled Jacobian below which a parameter is unconstrained.
RANK_TOLERANCE = 1e-8


@dataclass(frozen=True, slots=True, kw_only=True)
class CalibrationOptions:
    """How to calibrate. ``n_starts``: the paper's starting points (used by the paper's method, and by the
    fast path for planar objects); ``fov_guess_deg``: the starting field of view on the sphere;
    ``pixel_aspect``: fy / fx, fixed unless ``fit_pixel_aspect`` (then the paper's start)."""

    method: Method = "fast"
    fix_principal_point: bool = False
    principal_point: tuple[float, float] | None = None  # None: the image centre, when fixed
    distortion: bool = False
    n_starts: int = 24
    fov_guess_deg: float = 50.0
    pixel_aspect: float = 1.0
    fit_pixel_aspect: bool = False

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise CalibrationError(f"calibration method = {self.method!r}: expected one of {', '.join(METHODS)}")
        if not 1 <= self.n_starts <= 10_000:
            raise CalibrationError(f"calibration n_starts = {self.n_starts!r}: expected 1 to 10000")
        if not 1.0 <= self.fov_guess_deg <= 170.0:
            raise CalibrationError(f"calibration fov_guess_deg = {self.fov_guess_deg!r}: expected 1 to 170")
        if not (math.isfinite(self.pixel_aspect) and MIN_PIXEL_ASPECT <= self.pixel_aspect <= MAX_PIXEL_ASPECT):
            raise CalibrationError(
                f"calibration pixel_aspect = {self.pixel_aspect!r}: expected fy / fx in "
                f"[{MIN_PIXEL_ASPECT:g}, {MAX_PIXEL_ASPECT:g}] (1 = square pixels, 0.5 = one PAL field)"
            )
        pp = self.principal_point
        if pp is not None and (len(pp) != 2 or not all(math.isfinite(c) for c in pp)):
            raise CalibrationError(f"calibration principal_point = {pp!r}: expected two finite pixel coordinates")


@dataclass(frozen=True, slots=True, kw_only=True)
class LocalMinimum:
    """A distinct local minimum of eq. (1): its camera, cost (px^2), RMS and the start that found it."""

    camera: Camera
    cost_px2: float
    rms_px: float
    start: int


@dataclass(frozen=True, slots=True, kw_only=True)
class Calibration:
    """A calibrated camera and the evidence for it.

    ``residuals_uv_px`` (N, 2) is predicted minus clicked pixels; ``covariance`` (p, p) is over
    ``parameter_names`` in display units (degrees, pixels, metres).
    """

    camera: Camera
    method: Method
    residuals_uv_px: Array
    parameter_names: tuple[str, ...]
    covariance: Array
    minima: tuple[LocalMinimum, ...]
    warnings: tuple[str, ...] = field(default=())

    @property
    def parameter_covariance(self) -> ParameterCovariance:
        return ParameterCovariance(names=self.parameter_names, matrix=self.covariance)

    @property
    def residuals_px(self) -> Array:
        """Per-point pixel distance (N,)."""
        return np.asarray(np.linalg.norm(self.residuals_uv_px, axis=1), dtype=float)

    @property
    def rms_px(self) -> float:
        return float(np.sqrt(np.mean(np.sum(self.residuals_uv_px**2, axis=1))))

    @property
    def uncertainty(self) -> dict[str, float]:
        """One standard deviation per free parameter, display units."""
        std = np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))
        return {name: float(s) for name, s in zip(self.parameter_names, std, strict=True)}

    def report_json(self) -> dict[str, Any]:
        """The calibration report fields of CAMERA.json (the camera's own fields come from `Camera`)."""
        return {
            "method": self.method,
            "n_points": int(len(self.residuals_uv_px)),
            "rms_px": self.rms_px,
            "residuals_px": self.residuals_px.tolist(),
            "residuals_uv_px": self.residuals_uv_px.tolist(),
            "uncertainty": self.uncertainty,
            "covariance": {"parameters": list(self.parameter_names), "matrix": self.covariance.tolist()},
            "local_minima": [{"rms_px": m.rms_px, "position": list(m.camera.position)} for m in self.minima],
            "warnings": list(self.warnings),
        }


def _distinct(a: Camera, b: Camera, distance_m: float) -> tuple[bool, float, float]:
    gap_m = float(np.linalg.norm(np.subtract(a.position, b.position)))
    cos = (np.trace(a.R @ b.R.T) - 1.0) / 2.0
    angle_deg = math.degrees(math.acos(max(-1.0, min(1.0, cos))))
    return gap_m > SAME_POSITION_FRACTION * distance_m or angle_deg > SAME_ANGLE_DEG, gap_m, angle_deg


def _minima(fits: list[Fit], n: int, image_size: tuple[int, int], centre: Array) -> list[LocalMinimum]:
    """Distinct minima, best first."""
    out: list[LocalMinimum] = []
    for fit in sorted((f for f in fits if f.converged), key=lambda f: (f.cost_px2, f.start)):
        cam = camera_from_params(fit.full, image_size)
        distance = float(np.linalg.norm(np.subtract(cam.position, centre)))
        if all(_distinct(cam, m.camera, distance)[0] for m in out):
            rms = math.sqrt(fit.cost_px2 / n)
            out.append(LocalMinimum(camera=cam, cost_px2=fit.cost_px2, rms_px=rms, start=fit.start))
    return out


def _ambiguity_warnings(minima: list[LocalMinimum], centre: Array) -> list[str]:
    if len(minima) < 2:
        return []
    best = minima[0]
    distance = float(np.linalg.norm(np.subtract(best.camera.position, centre)))
    warnings = []
    for other in minima[1:]:
        if other.rms_px <= max(CLOSE_RMS_FACTOR * best.rms_px, best.rms_px + CLOSE_RMS_PX):
            _, gap_m, angle_deg = _distinct(best.camera, other.camera, distance)
            warnings.append(
                f"two distinct camera poses fit almost equally well: rms {best.rms_px:.3f} px at position "
                f"{np.round(best.camera.position, 3).tolist()} and {other.rms_px:.3f} px at "
                f"{np.round(other.camera.position, 3).tolist()} ({gap_m:.3f} m, {angle_deg:.1f} deg apart); "
                "the clicks do not decide between them: add points spread in depth, or check the clicks"
            )
    return warnings


def _covariance(problem: Problem, full: Array) -> tuple[tuple[str, ...], Array]:
    """Parameter covariance in display units over the free parameters, or `CalibrationError`."""
    euler = Problem(xyz=problem.xyz, uv=problem.uv, image_size=problem.image_size, free=problem.free, fixed=full)
    r, jac = euler.residuals_and_jacobian(full[problem.free])
    names = tuple(name for name, free in zip(DISPLAY_NAMES, problem.free, strict=True) if free)
    col = np.linalg.norm(jac, axis=0)
    col = np.where(col > 0, col, 1.0)
    u, s, vt = np.linalg.svd(jac / col, full_matrices=False)
    if s[-1] < RANK_TOLERANCE * s[0]:
        weak = [names[i] for i in np.flatnonzero(np.abs(vt[-1]) > 0.3)]
        raise CalibrationError(
            f"calibration: the points do not constrain {', '.join(weak)} (the Jacobian at the solution is rank "
            "deficient): add points spread over the object in depth and across the image"
        )
    dof = len(r) - len(names)
    s2 = float(r @ r) / dof if dof > 0 else 0.0
    inv = (vt.T / s**2) @ vt / np.outer(col, col)
    scale = TO_DISPLAY[problem.free]
    return names, s2 * inv * np.outer(scale, scale)


def calibrate(
    xyz: ArrayLike, uv: ArrayLike, image_size: tuple[int, int], options: CalibrationOptions | None = None
) -> Calibration:
    """Calibrate one camera from matches xyz (N, 3) metres <-> uv (N, 2) pixels in a W x H image."""
    opts = options or CalibrationOptions()
    size = checks.check_image_size(image_size)
    pts, pix = checks.check_matches(xyz, uv, size, planar_ok=opts.fix_principal_point)
    n = len(pts)
    free = np.ones(N_PARAMS, dtype=bool)
    free[9:11] = opts.distortion
    free[ASPECT] = opts.fit_pixel_aspect
    centre_px = np.array([(size[0] - 1) / 2.0, (size[1] - 1) / 2.0])
    pp0 = centre_px if opts.principal_point is None else np.asarray(opts.principal_point, dtype=float)
    if opts.fix_principal_point:
        free[1:3] = False
    problem = Problem(xyz=pts, uv=pix, image_size=size, free=free, fixed=blank_params(opts.pixel_aspect))
    fov0 = math.radians(opts.fov_guess_deg)
    fits: list[Fit] = []
    if opts.method == "paper":
        for i, start in enumerate(sphere_starts(pts, pix, size, opts.n_starts, fov0, pp0, opts.pixel_aspect)):
            fit = conjugate_gradient(problem, start, i)
            if fit is not None:
                fits.append(fit)
    else:
        pp_fixed = pp0 if opts.fix_principal_point else None
        aspect_fixed = None if opts.fit_pixel_aspect else opts.pixel_aspect
        dlt = None if checks.is_planar(pts) else dlt_start(pts, pix, size, pp_fixed, aspect_fixed)
        fit = levenberg_marquardt(problem, dlt, 0) if dlt is not None else None
        if fit is not None:
            fits.append(fit)
        else:
            starts = sphere_starts(pts, pix, size, opts.n_starts, fov0, pp0, opts.pixel_aspect)
            for i, start in enumerate(starts, start=1):
                fit = levenberg_marquardt(problem, start, i)
                if fit is not None:
                    fits.append(fit)
    if not fits:
        raise CalibrationError(
            f"calibration ({opts.method}): no start converged to a camera with every point in front of it: "
            "check that the clicks match the 3D points (same order) and the image size"
        )
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    minima = _minima(fits, n, size, centre)
    best = min(fits, key=lambda f: (f.cost_px2, f.start))
    names, covariance = _covariance(problem, best.full)
    camera = camera_from_params(best.full, size)
    residuals = camera.project(pts) - pix
    warnings = _ambiguity_warnings(minima, centre)
    if not best.converged:
        warnings.append(
            f"the {opts.method} minimiser stopped before converging (rms {math.sqrt(best.cost_px2 / n):.3f} px): "
            "check the clicks, or try the other method"
        )
    for message in warnings:
        logger.warning(message)
    logger.info(
        "calibrated (%s) from %d points: rms %.3f px, %d distinct minima from %d fits",
        opts.method,
        n,
        math.sqrt(best.cost_px2 / n),
        len(minima),
        len(fits),
    )
    return Calibration(
        camera=camera,
        method=opts.method,
        residuals_uv_px=residuals,
        parameter_names=names,
        covariance=covariance,
        minima=tuple(minima),
        warnings=tuple(warnings),
    )
