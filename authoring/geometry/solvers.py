"""The two minimisers of eq. (1): the paper's conjugate gradient and the fast Levenberg-Marquardt.

- `conjugate_gradient`: scipy's nonlinear CG (``minimize(method='CG')``, Polak-Ribiere) on the cost
  of eq. (1) with its analytic gradient, in the paper's Euler parametrisation. Plain CG on this cost
  barely moves (measured: 3000 iterations from a start on the sphere without reaching the minimum),
  because pixels per radian, per pixel and per metre differ by orders of magnitude and field of view
  and distance form a long narrow valley. So CG runs in whitened variables (preconditioned by the
  Gauss-Newton Hessian ``J^T J`` at the round's start) and restarts every `CG_ROUND_ITER` iterations
  with the preconditioner re-estimated, until the Gauss-Newton decrement shows a stationary point.
- `levenberg_marquardt`: MINPACK's LM (scipy ``least_squares(method='lm')``) on the residuals with the
  analytic Jacobian, rotation as a rotation vector on the left of the start's rotation.

Both are deterministic (no random numbers; fixed iteration limits) and return a `Fit` holding the full
Euler-mode parameter vector, or None where the minimiser ends with points behind the camera or an
impossible field of view (cheirality: eq. (1) also has minima with the object behind the camera).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares, minimize

from authoring.geometry import projection as pj
from authoring.geometry.parameter_vector import N_PARAMS, Problem

__all__ = ["Fit", "conjugate_gradient", "levenberg_marquardt"]

Array = NDArray[np.float64]

CG_ROUND_ITER = 3
CG_MAX_ROUNDS = 600
CG_DECREMENT_RTOL = 1e-12
CG_EIG_FLOOR = 1e-15
LM_MAX_NFEV = 2000


@dataclass(frozen=True, slots=True, kw_only=True)
class Fit:
    """One minimisation's end: full Euler-mode parameters (`N_PARAMS`,), cost (px^2), iterations, start index,
    and whether it met the convergence test (only converged ends count as local minima)."""

    full: Array
    cost_px2: float
    iterations: int
    start: int
    converged: bool = True


def _valid(problem: Problem, full: Array) -> bool:
    euler_problem = replace(problem, mode="euler", free=np.zeros(N_PARAMS, dtype=bool), fixed=full)
    return bool(np.all(np.isfinite(full))) and euler_problem.in_front(np.zeros(0))


def _cg_round(prob: Problem, theta0: Array) -> tuple[Array, float, int, bool]:
    """One preconditioned CG run from theta0: (theta, cost, iterations, converged at theta0)."""
    r0, jac0 = prob.residuals_and_jacobian(theta0)
    cost0 = float(r0 @ r0)
    # Change of variables z = W^-1 (theta - theta0) with W W^T = (J0^T J0)^-1: CG's search directions
    # are then conjugate for the start's Gauss-Newton Hessian, which removes the bad scaling between
    # pixels, radians and metres and the long fov/distance valley. Eigenvalues are floored so that W
    # exists where the Hessian is nearly singular.
    eigval, eigvec = np.linalg.eigh(jac0.T @ jac0)
    eigval = np.maximum(eigval, CG_EIG_FLOOR * max(float(eigval[-1]), 1e-300))
    whiten = eigvec / np.sqrt(eigval)  # W; theta = theta0 + W z, dcost/dz = W^T dcost/dtheta
    # The Gauss-Newton decrement: the cost decrease a full Gauss-Newton step would predict.
    decrement = float(np.sum((whiten.T @ (jac0.T @ r0)) ** 2))
    if decrement <= CG_DECREMENT_RTOL * cost0 or cost0 == 0.0:
        return theta0, cost0, 0, True

    def to_theta(z: Array) -> Array:
        return np.asarray(theta0 + whiten @ z, dtype=float)

    def cost_and_grad(z: Array) -> tuple[float, Array]:
        out = prob.evaluate(to_theta(z))
        if out is None:
            # Beyond the cheirality barrier eq. (1) is meaningless; an infinite cost makes the line
            # search step back instead of crossing into the mirrored solution.
            return math.inf, np.zeros_like(z)
        r, jac = out
        return float(r @ r), 2.0 * (whiten.T @ (jac.T @ r))

    result = minimize(
        cost_and_grad,
        np.zeros_like(theta0),
        jac=True,
        method="CG",
        options={"gtol": 1e-12, "maxiter": CG_ROUND_ITER},
    )
    if not float(result.fun) < cost0:
        return theta0, cost0, int(result.nit), False
    return to_theta(result.x), float(result.fun), int(result.nit), False


def conjugate_gradient(problem: Problem, start_full: Array, start_index: int) -> Fit | None:
    """Minimise eq. (1) from ``start_full`` by conjugate gradient (Euler parametrisation).

    CG restarts every `CG_ROUND_ITER` iterations with the preconditioner re-estimated at the current
    point, until the Gauss-Newton decrement there is below `CG_DECREMENT_RTOL` of the cost
    (converged), a round makes no progress, or `CG_MAX_ROUNDS` pass (not converged).
    """
    prob = replace(problem, mode="euler", fixed=start_full.copy())
    theta = start_full[prob.free]
    if not prob.in_front(theta):
        return None
    cost, iterations, converged = math.inf, 0, False
    for _ in range(CG_MAX_ROUNDS):
        new_theta, new_cost, nit, converged = _cg_round(prob, theta)
        iterations += nit
        stalled = new_cost >= cost
        theta, cost = new_theta, new_cost
        if converged or stalled:
            break
    full = prob.full(theta)
    if not math.isfinite(cost) or not _valid(problem, full):
        return None
    return Fit(full=full, cost_px2=cost, iterations=iterations, start=start_index, converged=converged)


def levenberg_marquardt(problem: Problem, start_full: Array, start_index: int) -> Fit | None:
    """Minimise eq. (1) from ``start_full`` by Levenberg-Marquardt (rotation-vector parametrisation)."""
    rotation0 = pj.rotation_from_euler(start_full[3:6])
    fixed = start_full.copy()
    fixed[3:6] = 0.0
    prob = replace(problem, mode="rotvec", rotation0=rotation0, fixed=fixed)
    theta0 = fixed[prob.free]
    if not prob.in_front(theta0):
        return None

    def fun(theta: Array) -> Array:
        return prob.residuals(theta)

    def jac(theta: Array) -> Array:
        return prob.residuals_and_jacobian(theta)[1]

    result = least_squares(fun, theta0, jac=jac, method="lm", max_nfev=LM_MAX_NFEV, x_scale="jac")
    full = prob.euler_full(result.x)
    if not _valid(problem, full):
        return None
    r = problem_residuals(problem, full)
    return Fit(
        full=full,
        cost_px2=float(r @ r),
        iterations=int(result.nfev),
        start=start_index,
        converged=bool(result.status > 0),
    )


def problem_residuals(problem: Problem, full: Array) -> Array:
    """Residuals (2N,) of a full Euler-mode parameter vector."""
    return replace(problem, mode="euler", free=np.zeros(N_PARAMS, dtype=bool), fixed=full).residuals(np.zeros(0))
