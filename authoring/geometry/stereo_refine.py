"""Joint refinement of a stereo pair: both cameras' object clicks, stereo matches and priors at once.

`calibrate` fits each camera alone to its object clicks (eq. (1)). With a 12-point object that leaves
each camera uncertain in ways that do not cancel in triangulation (measured in benchmarks/geometry.py:
the median 3D error of held-out points is ~1.3x that of the true cameras). `refine_stereo` minimises
one joint cost over both cameras:

- the object clicks of both cameras (the same eq. (1) terms as `calibrate`);
- optional **stereo matches** of other scene points, clicked or tracked in both views, whose 3D is
  unknown and estimated along with the cameras (a bundle adjustment). They pin the pair's relative
  geometry (epipolar geometry) far better than 12 object points do. Assumes the matches are correct
  (the same scene point in both views, not moving between the two exposures) and clicked with the same
  noise as the object; a match that does not fit the separately calibrated pair within
  `MAX_START_MATCH_PX` is refused rather than allowed to bend both cameras;
- optional priors (`authoring.geometry.priors`): principal point near a stated point, the baseline
  measured with a ruler, equal focal lengths; each with its sigma and stated assumptions.

Noise model: every click independent isotropic Gaussian, ``priors.click_noise_px`` (0.5 px unless
told), so the cost is a maximum-likelihood (maximum a posteriori with priors) fit. The covariance of
each camera is the marginal of ``s^2 (J^T J)^-1`` over the whole problem (``s^2 = SSR / (m - p)``), so it
accounts for the scene points' and the other camera's uncertainty. Nothing here runs unless asked:
`calibrate` and its outputs are unchanged. `refine_calibration` applies the one-camera prior
(principal point) to a single calibration. Deterministic, like `calibrate`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import CalibrationError
from authoring.geometry import checks
from authoring.geometry.bundle import Bundle
from authoring.geometry.calibration import RANK_TOLERANCE, Calibration, CalibrationOptions, calibrate
from authoring.geometry.camera import Camera
from authoring.geometry.parameter_vector import (
    ASPECT,
    DISPLAY_NAMES,
    N_PARAMS,
    TO_DISPLAY,
    Problem,
    blank_params,
    camera_from_params,
    params_from_camera,
)
from authoring.geometry.priors import CalibrationPriors
from authoring.geometry.triangulation import triangulate

__all__ = ["MAX_START_MATCH_PX", "StereoRefinement", "calibrate_stereo", "refine_calibration", "refine_stereo"]

logger = logging.getLogger(__name__)

Array = NDArray[np.float64]

# A stereo match reprojecting further than this from its clicks with the separately calibrated
# cameras is refused as a probable mismatch.
MAX_START_MATCH_PX = 20.0
# A refined residual beyond this many click sigmas is reported (a probable bad click or match).
OUTLIER_SIGMAS = 5.0


@dataclass(frozen=True, slots=True, kw_only=True)
class StereoRefinement:
    """Both refined calibrations, the scene points estimated from the matches and their residuals.

    ``scene_xyz`` (M, 3) metres; ``scene_residuals_uv_px`` (M, 4) predicted - clicked as
    (u_left, v_left, u_right, v_right); ``baseline_m`` the refined distance between the camera centres.
    """

    left: Calibration
    right: Calibration
    scene_xyz: Array
    scene_residuals_uv_px: Array
    priors: CalibrationPriors
    baseline_m: float
    warnings: tuple[str, ...] = field(default=())

    @property
    def scene_rms_px(self) -> float:
        r = self.scene_residuals_uv_px
        return float(np.sqrt(np.mean(r**2) * 2.0)) if len(r) else 0.0

    def report_json(self) -> dict[str, Any]:
        """The ``stereo_refinement`` block written next to each refined camera."""
        return {
            "n_matches": int(len(self.scene_xyz)),
            "match_rms_px": self.scene_rms_px,
            "baseline_m": self.baseline_m,
            "priors": self.priors.to_json(),
            "warnings": list(self.warnings),
        }


def _free_mask(options: CalibrationOptions) -> NDArray[np.bool_]:
    free = np.ones(N_PARAMS, dtype=bool)
    free[9:11] = options.distortion
    free[ASPECT] = options.fit_pixel_aspect
    if options.fix_principal_point:
        free[1:3] = False
    return free


def _scene_clicks(scene_uv_left: ArrayLike | None, scene_uv_right: ArrayLike | None) -> tuple[Array, Array]:
    if scene_uv_left is None and scene_uv_right is None:
        return np.zeros((0, 2)), np.zeros((0, 2))
    if scene_uv_left is None or scene_uv_right is None:
        raise CalibrationError("stereo refinement: scene matches need the clicks of both views (left and right)")
    left = np.asarray(scene_uv_left, dtype=float)
    right = np.asarray(scene_uv_right, dtype=float)
    if left.ndim != 2 or left.shape[1:] != (2,) or left.shape != right.shape:
        raise CalibrationError(
            f"stereo refinement: scene matches of shapes {left.shape} and {right.shape}: expected two (M, 2) arrays"
        )
    bad = checks.first_non_finite(left, right)
    if bad is not None:
        raise CalibrationError(f"stereo refinement: scene match {bad} is not finite: expected pixel numbers")
    return left, right


def _check_start_matches(left: Camera, right: Camera, uv_l: Array, uv_r: Array) -> Array:
    """Triangulate the matches with the separate calibrations; refuse mismatches and points behind."""
    tri = triangulate(left, right, uv_l, uv_r)
    err = np.max(tri.reprojection_px, axis=1)
    behind = (left.depth(tri.xyz) <= 0) | (right.depth(tri.xyz) <= 0)
    bad = np.flatnonzero((err > MAX_START_MATCH_PX) | behind | ~np.isfinite(err))
    if bad.size:
        i = int(bad[0])
        raise CalibrationError(
            f"stereo refinement: scene match {i} (left {uv_l[i].round(2).tolist()}, right {uv_r[i].round(2).tolist()}) "
            f"reprojects {float(err[i]):.1f} px from its clicks with the separately calibrated cameras"
            f"{' and lies behind a camera' if behind[i] else ''} ({bad.size} such matches; allowed: "
            f"{MAX_START_MATCH_PX:g} px, in front of both): a wrong match or the left/right files swapped; remove it"
        )
    return np.asarray(tri.xyz, dtype=float)


def _covariances(bundle: Bundle, fulls: list[Array], scene: Array) -> list[tuple[tuple[str, ...], Array]]:
    """Per camera, the marginal covariance over its free parameters in display units."""
    problems = bundle.euler_problems(fulls)
    theta = bundle.pack(problems, scene)
    r, jac = bundle.evaluate(theta, problems)
    col = np.linalg.norm(jac, axis=0)
    col = np.where(col > 0, col, 1.0)
    scaled = jac / col
    # Eigen-decomposition of the (column-scaled) normal matrix: its eigenvalues are the squared singular
    # values of the Jacobian, at a fraction of the SVD's cost for a few hundred scene-point columns.
    eigval, eigvec = np.linalg.eigh(scaled.T @ scaled)
    if eigval[0] < (RANK_TOLERANCE * math.sqrt(max(float(eigval[-1]), 0.0))) ** 2 or eigval[0] <= 0.0:
        raise CalibrationError(
            "stereo refinement: the joint problem does not constrain every parameter (rank deficient): add object "
            "points spread in depth, or matches spread across both images"
        )
    dof = len(r) - len(theta)
    s2 = float(r @ r) / dof if dof > 0 else 0.0
    inv = (eigvec / eigval) @ eigvec.T / np.outer(col, col)
    out, offset = [], 0
    for prob in problems:
        sl = slice(offset, offset + prob.n_free)
        names = tuple(n for n, free in zip(DISPLAY_NAMES, prob.free, strict=True) if free)
        scale = TO_DISPLAY[prob.free]
        out.append((names, s2 * inv[sl, sl] * np.outer(scale, scale)))
        offset += prob.n_free
    return out


def _outlier_warnings(what: str, residuals: Array, noise_px: float) -> list[str]:
    dist = np.linalg.norm(residuals.reshape(len(residuals), -1, 2), axis=2).max(axis=1) if len(residuals) else residuals
    bad = np.flatnonzero(dist > OUTLIER_SIGMAS * noise_px)
    if not bad.size:
        return []
    return [
        f"{bad.size} {what} fit worse than {OUTLIER_SIGMAS:g} x the click noise ({noise_px:g} px) after the "
        f"refinement (worst: {what} {int(bad[np.argmax(dist[bad])])}, {float(dist.max()):.2f} px): check them"
    ]


def _solve(
    calibrations: list[Calibration],
    objects: list[tuple[Array, Array]],
    scene_uv: list[Array],
    priors: CalibrationPriors,
    options: CalibrationOptions,
) -> tuple[list[Calibration], Array, Array, list[str]]:
    free = _free_mask(options)
    problems = [
        Problem(xyz=xyz, uv=uv, image_size=cal.camera.image_size, free=free, fixed=blank_params(options.pixel_aspect))
        for cal, (xyz, uv) in zip(calibrations, objects, strict=True)
    ]
    bundle = Bundle(problems=problems, scene_uv=scene_uv if len(scene_uv[0]) else [], priors=priors)
    starts = [params_from_camera(c.camera) for c in calibrations]
    scene0 = (
        _check_start_matches(calibrations[0].camera, calibrations[1].camera, scene_uv[0], scene_uv[1])
        if bundle.n_scene
        else np.zeros((0, 3))
    )
    solution = bundle.solve(starts, scene0)
    cams = [camera_from_params(f, p.image_size) for f, p in zip(solution.fulls, problems, strict=True)]
    for cam, (xyz, _) in zip(cams, objects, strict=True):
        if not np.all(cam.depth(xyz) > 0) or not np.all(cam.depth(solution.scene_xyz) > 0):
            raise CalibrationError(
                "stereo refinement: the refined cameras put points behind a camera: check the matches and priors"
            )
    warnings: list[str] = []
    if not solution.converged:
        warnings.append("the stereo refinement stopped before converging: check the clicks, matches and priors")
    covs = _covariances(bundle, solution.fulls, solution.scene_xyz)
    out = []
    for k, (cal, cam, (xyz, uv), (names, cov)) in enumerate(zip(calibrations, cams, objects, covs, strict=True)):
        residuals = cam.project(xyz) - uv
        warnings += _outlier_warnings(f"camera {k} object points", residuals, priors.click_noise_px)
        out.append(
            Calibration(
                camera=cam,
                method=cal.method,
                residuals_uv_px=residuals,
                parameter_names=names,
                covariance=cov,
                minima=(),
                warnings=cal.warnings,
            )
        )
    scene_res = np.zeros((0, 4))
    if bundle.n_scene:
        scene_res = np.hstack([c.project(solution.scene_xyz) - uv for c, uv in zip(cams, scene_uv, strict=True)])
        warnings += _outlier_warnings("scene matches", scene_res, priors.click_noise_px)
    for message in warnings:
        logger.warning(message)
    return out, solution.scene_xyz, scene_res, warnings


def refine_stereo(
    left: Calibration,
    right: Calibration,
    left_xyz: ArrayLike,
    left_uv: ArrayLike,
    right_xyz: ArrayLike,
    right_uv: ArrayLike,
    *,
    scene_uv_left: ArrayLike | None = None,
    scene_uv_right: ArrayLike | None = None,
    priors: CalibrationPriors | None = None,
    options: CalibrationOptions | None = None,
) -> StereoRefinement:
    """Refine two separate calibrations jointly (see the module docstring).

    ``left_xyz`` (N, 3) / ``left_uv`` (N, 2): the left camera's object matches (likewise right; the two
    objects may differ); ``scene_uv_left`` / ``scene_uv_right`` (M, 2): clicks of the same M scene points
    in both views; ``options`` only says which parameters are free (principal point, distortion), as in
    `calibrate`.
    """
    pri = priors or CalibrationPriors()
    opts = options or CalibrationOptions()
    objects = [
        checks.check_matches(xyz, uv, cal.camera.image_size, planar_ok=opts.fix_principal_point)
        for cal, xyz, uv in ((left, left_xyz, left_uv), (right, right_xyz, right_uv))
    ]
    scene_l, scene_r = _scene_clicks(scene_uv_left, scene_uv_right)
    cals, scene, scene_res, warnings = _solve([left, right], objects, [scene_l, scene_r], pri, opts)
    baseline = float(np.linalg.norm(np.subtract(cals[0].camera.position, cals[1].camera.position)))
    logger.info(
        "stereo refinement with %d matches: baseline %.4f m, object rms %.3f / %.3f px",
        len(scene),
        baseline,
        cals[0].rms_px,
        cals[1].rms_px,
    )
    return StereoRefinement(
        left=cals[0],
        right=cals[1],
        scene_xyz=scene,
        scene_residuals_uv_px=scene_res,
        priors=pri,
        baseline_m=baseline,
        warnings=tuple(warnings),
    )


def calibrate_stereo(
    left_xyz: ArrayLike,
    left_uv: ArrayLike,
    left_size: tuple[int, int],
    right_xyz: ArrayLike,
    right_uv: ArrayLike,
    right_size: tuple[int, int],
    *,
    scene_uv_left: ArrayLike | None = None,
    scene_uv_right: ArrayLike | None = None,
    priors: CalibrationPriors | None = None,
    options: CalibrationOptions | None = None,
) -> StereoRefinement:
    """`calibrate` each camera (with ``options``), then `refine_stereo` the pair."""
    left = calibrate(left_xyz, left_uv, left_size, options)
    right = calibrate(right_xyz, right_uv, right_size, options)
    return refine_stereo(
        left,
        right,
        left_xyz,
        left_uv,
        right_xyz,
        right_uv,
        scene_uv_left=scene_uv_left,
        scene_uv_right=scene_uv_right,
        priors=priors,
        options=options,
    )


def refine_calibration(
    calibration: Calibration,
    xyz: ArrayLike,
    uv: ArrayLike,
    priors: CalibrationPriors,
    options: CalibrationOptions | None = None,
) -> Calibration:
    """One camera refit with its priors (only the principal point applies to a single camera)."""
    if priors.any_pair_prior:
        raise CalibrationError(
            "refining one camera: the baseline and equal-focal priors need both cameras: use calibrate_stereo "
            "(authoring calibrate-stereo)"
        )
    opts = options or CalibrationOptions()
    pts, pix = checks.check_matches(xyz, uv, calibration.camera.image_size, planar_ok=opts.fix_principal_point)
    empty = [np.zeros((0, 2))]
    cals, _, _, _ = _solve([calibration], [(pts, pix)], empty, priors, opts)
    if not math.isfinite(cals[0].rms_px):
        raise CalibrationError("refining one camera with priors: the fit diverged")
    return cals[0]
