"""The IK cost of the paper's eq. (2), with the joint-limit barrier of eq. (3).

    Cost(phi) = sum_i |P_tip_i(phi) - P_goal_i|^2 / L^2           tip term, dimensionless
              + sum_j barrier(phi_j)                             eq. (3), dimensionless
              + w * sum_j (phi_j - rest_j)^2 / sigma_j^2          rest prior, dimensionless

Units: positions in metres; the tip error is divided by the reference length `L = length_m`
(default 10 mm), so a tip miss of L costs 1, as does a joint deviation of one sigma from rest (angles
and sigma in radians); `prior_weight` w scales the prior (0 disables it). The paper leaves units open;
this scaling gives the prior and the barrier a meaning independent of the model's size.

The barrier (eq. 3) is summed over both limits of each joint: zero farther than `delta` from a limit,
`ln(delta / d)` at a distance d in (alpha, delta), continued linearly (value and slope matched) closer
than `alpha`. As printed in the paper it is continuous, smooth at alpha, and has a slope jump of
1/delta at delta (the fast solver treats those kinks explicitly). Both solvers minimise this same
function and keep every DOF inside [min, max] (the feasible box): the linear region alone cannot stop
a far goal from pulling a joint through its limit. For ranges narrower than 2 delta the two limits'
barriers overlap and add.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import ModelError
from authoring.model.fk import Kinematics
from authoring.model.model import Model

__all__ = ["CostParams", "IKProblem", "barrier"]

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class CostParams:
    """Parameters of the cost: reference length (m), barrier delta and alpha (rad), prior weight."""

    length_m: float = 0.01
    delta_rad: float = math.radians(5.0)
    alpha_rad: float = math.radians(0.5)
    prior_weight: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length_m) and self.length_m > 0):
            raise ModelError(f"ik length_m = {self.length_m}: expected a positive length in metres")
        if not (0 < self.alpha_rad < self.delta_rad and math.isfinite(self.delta_rad)):
            raise ModelError(
                f"ik barrier alpha = {self.alpha_rad} rad, delta = {self.delta_rad} rad: expected 0 < alpha < delta"
            )
        if not (math.isfinite(self.prior_weight) and self.prior_weight >= 0):
            raise ModelError(f"ik prior_weight = {self.prior_weight}: expected a finite number >= 0")


def barrier_value(phi: Array, lo: Array, hi: Array, delta: float, alpha: float) -> Array:
    """Eq. (3) values only (the cheap path of `barrier`, same arithmetic)."""
    dist = np.stack([phi - lo, hi - phi])
    value = np.where(dist < delta, np.log(delta / np.maximum(dist, alpha)), 0.0) + np.maximum(alpha - dist, 0.0) / alpha
    return np.asarray(value[0] + value[1], dtype=np.float64)


def barrier(phi: ArrayLike, lo: ArrayLike, hi: ArrayLike, delta: float, alpha: float) -> tuple[Array, Array, Array]:
    """Eq. (3) for each joint: values, first and second derivatives (same shape as `phi`).

    Per limit, with d the distance to it: `ln(delta / max(d, alpha)) + max(alpha - d, 0) / alpha` for
    d < delta, else 0. The slope is continuous at alpha and jumps by 1/delta at delta (eq. 3 is only
    C0 there; the derivative returned at exactly d = delta is the outer one, 0).
    """
    x = np.asarray(phi, dtype=np.float64)
    # (2, ...): the distance to the lower limit, to the upper limit
    dist = np.stack([x - np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64) - x])
    inside = dist < delta
    clamped = np.maximum(dist, alpha)
    value = np.where(inside, np.log(delta / clamped), 0.0) + np.maximum(alpha - dist, 0.0) / alpha
    slope = np.where(inside, -1.0 / clamped, 0.0)  # d value / d dist
    curv = np.where(inside & (dist >= alpha), 1.0 / clamped**2, 0.0)
    # d dist / d phi is +1 for the lower limit and -1 for the upper one.
    return value[0] + value[1], slope[0] - slope[1], curv[0] + curv[1]


@lru_cache(maxsize=16)
def _kinematics(model: Model) -> Kinematics:
    return Kinematics(model, nodes="tips")


class IKProblem:
    """The cost of one frame: goals for some tips, the root pose, the parameters, the free DOFs.

    `goals` maps tip names to `(3,)` world positions in metres; `world_from_model` is the root pose
    (4x4, the animator's); `active` names the DOFs the solver may change (default: all); the others stay
    at the start values.
    """

    def __init__(
        self,
        model: Model,
        goals: Mapping[str, ArrayLike],
        *,
        world_from_model: ArrayLike | None = None,
        params: CostParams | None = None,
        active: Iterable[str] | None = None,
    ) -> None:
        self.model = model
        self.params = params or CostParams()
        self.kin = _kinematics(model)
        if not goals:
            raise ModelError(f"ik: no goals; give goal positions for some of the tips {', '.join(model.tips)}")
        tip_index = {t: i for i, t in enumerate(model.tips)}
        for name in goals:
            if name not in tip_index:
                raise ModelError(
                    f"ik goal {name!r}: not a tip of model {model.name!r}; tips are {', '.join(model.tips)}"
                )
        self.goal_names = tuple(goals)
        self._goal_tips = np.array([tip_index[n] for n in self.goal_names], dtype=np.int64)
        # All tips in model order: the tip arrays need no gather (the common case, and the fast one).
        self._all_tips = self.goal_names == tuple(model.tips)
        g = np.array([np.asarray(goals[n], dtype=np.float64) for n in self.goal_names])
        if g.shape != (len(self.goal_names), 3) or not np.all(np.isfinite(g)):
            raise ModelError(f"ik goals: expected finite [x, y, z] metres per tip, got shape {g.shape}")
        self.goals_m = g
        self.world_from_model = (
            np.eye(4) if world_from_model is None else np.asarray(world_from_model, dtype=np.float64)
        )
        if self.world_from_model.shape != (4, 4):
            raise ModelError(f"ik world_from_model shape {self.world_from_model.shape}: expected (4, 4)")
        self.lo, self.hi = model.dofs.limits()
        self.rest = model.dofs.rest()
        sigma = model.dofs.sigma()
        self._w_prior = self.params.prior_weight / sigma**2  # 0 where sigma is inf
        names = model.dofs.names
        if active is None:
            self.active = np.ones(len(names), dtype=bool)
        else:
            wanted = set(active)
            unknown = sorted(wanted - set(names))
            if unknown:
                raise ModelError(
                    f"ik active dof {unknown[0]!r}: not in model {model.name!r}; dofs are {', '.join(names)}"
                )
            self.active = np.array([n in wanted for n in names], dtype=bool)
        self._inv_l2 = 1.0 / self.params.length_m**2
        self._all_active = bool(self.active.all())
        self._diag = np.arange(len(self.lo))
        self._last_q: Array | None = None
        self._last_err: Array | None = None

    @property
    def n_dofs(self) -> int:
        return len(self.lo)

    def clip(self, phi: ArrayLike) -> Array:
        """`phi` projected into the DOF limits."""
        return np.clip(np.asarray(phi, dtype=np.float64), self.lo, self.hi)

    def _terms_many(self, q: Array, err: Array | None = None) -> tuple[Array, Array, Array, Array]:
        """Tip, barrier and prior terms `(P,)` of `(P, D)` poses, and the tip errors `(P, G, 3)` in m."""
        if err is None:
            err = self.kin.tips(q, self.world_from_model)[:, self._goal_tips] - self.goals_m
        b = barrier_value(q, self.lo, self.hi, self.params.delta_rad, self.params.alpha_rad)
        tips = np.sum(err * err, axis=(1, 2)) * self._inv_l2
        return tips, b.sum(axis=1), np.sum(self._w_prior * (q - self.rest) ** 2, axis=1), err

    def cost_many(self, phi: ArrayLike) -> Array:
        """Eq. (2) at each row of `(P, D)` radians -> `(P,)`."""
        tips, bar, prior, _ = self._terms_many(np.asarray(phi, dtype=np.float64))
        return np.asarray(tips + bar + prior)

    def cost(self, phi: ArrayLike) -> float:
        """Eq. (2) at `(D,)` radians."""
        return float(self.cost_many(np.asarray(phi, dtype=np.float64)[None])[0])

    def report(self, phi: ArrayLike) -> tuple[float, dict[str, float], Array]:
        """Cost (exactly `cost(phi)`), its three terms and the residuals `(G,)` in metres, in one pass."""
        q = np.asarray(phi, dtype=np.float64)[None]
        # The tip errors of the last `derivatives` call at this very pose are the same numbers: reuse them.
        known = self._last_err if self._last_q is not None and np.array_equal(self._last_q, q[0]) else None
        tips, bar, prior, err = self._terms_many(q, known)
        terms = {"tips": float(tips[0]), "barrier": float(bar[0]), "prior": float(prior[0])}
        return float((tips + bar + prior)[0]), terms, np.sqrt(np.sum(err[0] ** 2, axis=-1))

    def terms(self, phi: ArrayLike) -> dict[str, float]:
        """The three terms of the cost at `phi` (each dimensionless)."""
        return self.report(phi)[1]

    def derivatives(self, phi: ArrayLike, *, newton: bool = True) -> tuple[float, Array, Array]:
        """Cost, gradient `(D,)` and Hessian `(D, D)` at `phi`.

        The Hessian is exact away from the barrier's kinks: `2 J^T J` plus (with `newton`) the tips'
        second derivatives weighted by their errors, the barrier's curvature and the prior's. With
        `newton=False` it is the Gauss-Newton matrix (no second derivatives of the tips). Rows and
        columns of inactive DOFs, and their gradient, are zero.
        """
        q = np.asarray(phi, dtype=np.float64)
        tips, jac, axes = self.kin.derivatives(q, self.world_from_model)
        if not self._all_tips:
            tips, jac = tips[:, self._goal_tips], jac[:, self._goal_tips]
        err3 = tips[0] - self.goals_m  # metres; the 1/L^2 scale is applied to the products
        self._last_q, self._last_err = q.copy(), err3[None]
        err = err3.reshape(-1)
        j = jac[0].reshape(-1, self.n_dofs)
        b, b1, b2 = barrier(q, self.lo, self.hi, self.params.delta_rad, self.params.alpha_rad)
        dev = q - self.rest
        w2 = 2.0 * self._inv_l2
        cost = float(err @ err * self._inv_l2 + b.sum() + np.sum(self._w_prior * dev**2))
        grad = w2 * (j.T @ err) + b1 + 2.0 * self._w_prior * dev
        hess = j.T @ j
        if newton:
            hess += self.kin.weighted_hessian(jac, axes, err3[None])[0]
        hess *= w2
        hess[self._diag, self._diag] += b2 + 2.0 * self._w_prior
        if not self._all_active:
            off = ~self.active
            grad[off] = 0.0
            hess[off, :] = 0.0
            hess[:, off] = 0.0
        return cost, grad, hess

    def cost_and_gradient(self, phi: ArrayLike) -> tuple[float, Array]:
        """Cost and gradient `(D,)` (zero for inactive DOFs)."""
        q = np.asarray(phi, dtype=np.float64)
        tips, jac = self.kin.tips_and_jacobian(q, self.world_from_model)
        err = (tips[0, self._goal_tips] - self.goals_m).reshape(-1)
        j = jac[0, self._goal_tips].reshape(-1, self.n_dofs)
        b, b1, _ = barrier(q, self.lo, self.hi, self.params.delta_rad, self.params.alpha_rad)
        dev = q - self.rest
        cost = float(err @ err * self._inv_l2 + b.sum() + np.sum(self._w_prior * dev**2))
        grad = 2.0 * self._inv_l2 * (j.T @ err) + b1 + 2.0 * self._w_prior * dev
        grad[~self.active] = 0.0
        return cost, grad

    def numeric_gradient(self, phi: ArrayLike, step_rad: float = 1e-6) -> Array:
        """Central differences of the cost over the active DOFs (one batched evaluation)."""
        q = np.asarray(phi, dtype=np.float64)
        idx = np.flatnonzero(self.active)
        probes = np.repeat(q[None], 2 * len(idx), axis=0)
        probes[np.arange(len(idx)), idx] += step_rad
        probes[len(idx) + np.arange(len(idx)), idx] -= step_rad
        values = self.cost_many(probes)
        grad = np.zeros_like(q)
        grad[idx] = (values[: len(idx)] - values[len(idx) :]) / (2 * step_rad)
        return grad
