"""A joint least-squares problem over one or two cameras, unknown scene points and priors.

The parameter vector is ``[camera 0 free params, camera 1 free params, scene points (M, 3) flat]``;
each camera block is the free subset of the full parameter vector of `authoring.geometry.parameter_vector` (rotation as
a rotation vector on the left of the start's rotation while solving, Euler angles for the covariance).
Residuals, in pixels: every camera's object clicks (predicted - clicked, as eq. (1)), then, with two
cameras, the clicks of the M scene points in both views (their 3D unknown, estimated with the cameras:
a bundle adjustment), then the prior rows of `authoring.geometry.priors`. The calibration object fixes
the world frame and scale, so there is no gauge freedom to remove. The Jacobian is analytic and dense
(M is at most a few hundred here); MINPACK's Levenberg-Marquardt solves it, deterministically.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares

from authoring.geometry import projection as pj
from authoring.geometry.parameter_vector import ASPECT, N_PARAMS, Problem, radial
from authoring.geometry.priors import CalibrationPriors, prior_residuals

__all__ = ["Bundle", "BundleSolution"]

Array = NDArray[np.float64]

MAX_NFEV = 200


@dataclass(frozen=True, slots=True, kw_only=True)
class BundleSolution:
    """Full Euler-mode parameter vectors (N_PARAMS,) per camera, scene points (M, 3), and whether LM converged."""

    fulls: list[Array]
    scene_xyz: Array
    converged: bool


@dataclass(frozen=True, slots=True, kw_only=True)
class Bundle:
    """Per camera: its object `Problem` (xyz, clicks, image size, free mask); the scene points' clicks
    per camera ((M, 2) each, M = 0 for none) and the priors."""

    problems: list[Problem]
    scene_uv: list[Array]
    priors: CalibrationPriors

    @property
    def n_scene(self) -> int:
        return int(len(self.scene_uv[0])) if self.scene_uv else 0

    def _layout(self) -> tuple[list[int], int]:
        offsets, total = [], 0
        for p in self.problems:
            offsets.append(total)
            total += p.n_free
        return offsets, total

    def evaluate(self, theta: Array, problems: list[Problem]) -> tuple[Array, Array]:
        """Residuals and Jacobian (rows: object clicks per camera, scene clicks per camera, priors)."""
        offsets, n_cam_params = self._layout()
        m = self.n_scene
        scene = theta[n_cam_params:].reshape(m, 3)
        blocks_r: list[Array] = []
        blocks_j: list[Array] = []
        fulls: list[Array] = []
        for k, prob in enumerate(problems):
            theta_k = theta[offsets[k] : offsets[k] + prob.n_free]
            fulls.append(prob.full(theta_k))
            r_obj, j_obj = prob.residuals_and_jacobian(theta_k)
            block = np.zeros((len(r_obj), len(theta)))
            block[:, offsets[k] : offsets[k] + prob.n_free] = j_obj
            blocks_r.append(r_obj)
            blocks_j.append(block)
        for k, prob in enumerate(problems):
            if m == 0:
                break
            seen = replace(prob, xyz=scene, uv=self.scene_uv[k])
            theta_k = theta[offsets[k] : offsets[k] + prob.n_free]
            r_sc, j_sc = seen.residuals_and_jacobian(theta_k)
            block = np.zeros((2 * m, len(theta)))
            block[:, offsets[k] : offsets[k] + prob.n_free] = j_sc
            # A pixel depends on (point - camera centre): its derivative by the point is minus that by
            # the centre, j_xyz R, computed here directly (the centre may be a masked-out parameter).
            full = fulls[k]
            xc = (scene - full[6:9]) @ prob.rotation(full).T
            f = pj.focal_from_fov(float(full[0]), prob.image_size[0])
            _, j_xc, _ = pj.projection_jacobians(xc, f, full[1:3], radial(full), float(full[ASPECT]))
            j_point = j_xc @ prob.rotation(full)  # (M, 2, 3)
            rows = np.arange(2 * m).reshape(m, 2)
            cols = n_cam_params + np.arange(3 * m).reshape(m, 3)
            block[rows[:, :, None], cols[:, None, :]] = j_point
            blocks_r.append(r_sc)
            blocks_j.append(block)
        r_pr, j_full = prior_residuals(self.priors, fulls, [p.image_size for p in problems])
        if len(r_pr):
            block = np.zeros((len(r_pr), len(theta)))
            for k, prob in enumerate(problems):
                block[:, offsets[k] : offsets[k] + prob.n_free] = j_full[:, N_PARAMS * k : N_PARAMS * (k + 1)][
                    :, prob.free
                ]
            blocks_r.append(r_pr)
            blocks_j.append(block)
        return np.concatenate(blocks_r), np.vstack(blocks_j)

    def _rotvec_problems(self, starts: list[Array]) -> list[Problem]:
        out = []
        for prob, start in zip(self.problems, starts, strict=True):
            fixed = start.copy()
            fixed[3:6] = 0.0
            out.append(replace(prob, mode="rotvec", rotation0=pj.rotation_from_euler(start[3:6]), fixed=fixed))
        return out

    def euler_problems(self, fulls: list[Array]) -> list[Problem]:
        return [replace(p, mode="euler", fixed=f.copy()) for p, f in zip(self.problems, fulls, strict=True)]

    def pack(self, problems: list[Problem], scene_xyz: Array) -> Array:
        return np.concatenate([p.fixed[p.free] for p in problems] + [np.asarray(scene_xyz, dtype=float).reshape(-1)])

    def solve(self, starts: list[Array], scene_xyz: Array) -> BundleSolution:
        """Levenberg-Marquardt from Euler-mode full vectors ``starts`` and scene points (M, 3)."""
        problems = self._rotvec_problems(starts)
        theta0 = self.pack(problems, scene_xyz)
        offsets, n_cam_params = self._layout()

        # MINPACK asks for the residuals and then the Jacobian at the same point: evaluate once.
        cache: dict[bytes, tuple[Array, Array]] = {}

        def both(theta: Array) -> tuple[Array, Array]:
            key = theta.tobytes()
            if key not in cache:
                cache.clear()
                cache[key] = self.evaluate(theta, problems)
            return cache[key]

        def fun(theta: Array) -> Array:
            return both(theta)[0]

        def jac(theta: Array) -> Array:
            return both(theta)[1]

        result = least_squares(fun, theta0, jac=jac, method="lm", x_scale="jac", max_nfev=MAX_NFEV)
        fulls = [p.euler_full(result.x[o : o + p.n_free]) for p, o in zip(problems, offsets, strict=True)]
        scene = result.x[n_cam_params:].reshape(-1, 3)
        return BundleSolution(fulls=fulls, scene_xyz=scene, converged=bool(result.status > 0))
