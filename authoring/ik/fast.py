"""The fast solver: damped Newton (Levenberg-Marquardt style) on the same cost, inside the limits.

Each iteration builds a quadratic model of the cost around `phi` from the analytic derivatives:
`H = 2 J^T J + 2 sum_t e_t . d2 p_t + diag(barrier'' + 2 w / sigma^2)` (the exact Hessian away from
the barrier's kinks; `hessian="gauss-newton"` drops the tips' second derivatives, which converges only
linearly when the prior leaves residual errors), solves `(H + lambda |diag H|) s = -g` over the free
DOFs, increasing lambda until that matrix is positive definite, stops the step at the first limit or
barrier kink on its way, and keeps it only if the true cost decreases; lambda follows Nielsen's (1999)
gain-ratio rule (doubles faster and faster after failures; after a success it shrinks by
`max(0.01, 1 - (2 rho - 1)^3)`, a floor lower than Nielsen's 1/3 so that one bad first step does not
leave ten slow damped ones behind it). It stops when
the model forecasts, or the step achieves, a negligible decrease (`ftol` relative), or when the free
gradient vanishes.

Free DOFs are the active ones not held at a limit by a gradient pointing outwards, nor held at a kink
of the barrier (eq. 3 has a slope jump of 1/delta at a distance delta from each limit; a minimum often
sits exactly there, and treating the kinks like the limits avoids zig-zagging across them).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from authoring.ik.cost import IKProblem

__all__ = ["FastSettings", "solve_fast"]

Array = NDArray[np.float64]


@dataclass(frozen=True, slots=True, kw_only=True)
class FastSettings:
    """Stopping rules and damping schedule of the Levenberg-Marquardt loop."""

    max_iterations: int = 100
    ftol: float = 1e-8
    xtol_rad: float = 1e-10
    gtol: float = 1e-9
    lambda_start: float = 1e-3
    lambda_max: float = 1e12
    hessian: Literal["newton", "gauss-newton"] = "newton"


def _breakpoints(problem: IKProblem) -> Array:
    """`(D, 4)` per DOF: the limits and the barrier's kinks at `delta` from them, sorted."""
    delta = problem.params.delta_rad
    return np.sort(np.stack([problem.lo, problem.lo + delta, problem.hi - delta, problem.hi], axis=1), axis=1)


def _kink_sides(problem: IKProblem, x: Array, g: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """Side-corrected gradient, curvature correction, and the DOFs held at a kink of the barrier.

    At a kink (a distance of exactly delta from a limit) the barrier's slope jumps by 1/delta, and which
    side `barrier` evaluated there depends on rounding. For DOFs at a kink this replaces that side's
    computed slope and curvature by the exact one-sided ones: a DOF is held when both one-sided slopes
    point into the kink; otherwise its gradient and curvature are those of the side it moves into.
    """
    delta, alpha = problem.params.delta_rad, problem.params.alpha_rad
    tol = 1e-12 * (1.0 + np.abs(x))
    at_lo = np.abs(x - problem.lo - delta) <= tol
    at_hi = np.abs(problem.hi - x - delta) <= tol
    curv_fix = np.zeros_like(x)
    hold = np.zeros(x.shape, dtype=bool)
    kinks = np.flatnonzero(at_lo | at_hi)
    if kinks.size == 0:
        return g, curv_fix, hold
    g = g.copy()
    inv = 1.0 / delta
    for j in kinks.tolist():  # a few DOFs at most: scalar arithmetic is cheaper than array calls
        lower = bool(at_lo[j])
        d = float(x[j] - problem.lo[j]) if lower else float(problem.hi[j] - x[j])
        # What `barrier` put in for this side: slope 1/d (towards the limit) inside, and curvature.
        inside = d < delta
        slope = 1.0 / max(d, alpha) if inside else 0.0
        curv = 1.0 / max(d, alpha) ** 2 if inside and d >= alpha else 0.0
        smooth = float(g[j]) + (slope if lower else -slope)
        # Lower kink: going up leaves the barrier (slope 0), down enters it (-1/delta); upper mirrored.
        g_up = smooth + (0.0 if lower else inv)
        g_dn = smooth - (inv if lower else 0.0)
        if g_up >= 0.0 >= g_dn:
            hold[j] = True
            continue
        up = g_up < 0.0
        g[j] = g_up if up else g_dn
        entering = up != lower  # moving into the barrier: down from a lower kink, up from an upper one
        curv_fix[j] = (inv * inv if entering else 0.0) - curv
    return g, curv_fix, hold


def _piece(x: Array, bps: Array) -> tuple[Array, Array]:
    """Per DOF, the nearest breakpoints below and above `x` (not counting one `x` sits on)."""
    eps = 1e-12 * (1.0 + np.abs(x))[:, None]
    above = np.where(bps > x[:, None] + eps, bps, bps[:, -1:]).min(axis=1)
    below = np.where(bps < x[:, None] - eps, bps, bps[:, :1]).max(axis=1)
    return below, above


def _trial(
    x: Array, g_free: Array, a: Array, free: NDArray[np.intp], below: Array, above: Array
) -> tuple[Array, Array, bool]:
    """The damped Newton step over `free`, stopped at the breakpoints (limits, kinks) on its way.

    `a` is the damped Hessian block of the free DOFs (LinAlgError unless positive definite). A DOF
    whose step would cross a breakpoint is stopped on it and the step of the others is solved again
    with that DOF's move fixed (an active-set step), at most four times; then the rest is clipped.
    Returns the trial point, the move of the free DOFs, and whether a breakpoint stopped the step.
    """
    np.linalg.cholesky(a)  # only a positive definite model gives a descent step
    everything = free.size == x.size
    lo, hi = (below, above) if everything else (below[free], above[free])
    base = x if everything else x[free]
    move: Array = np.asarray(np.linalg.solve(a, -g_free), dtype=np.float64)
    target = np.minimum(np.maximum(base + move, lo), hi)
    hit = target != base + move
    truncated = bool(hit.any())
    moving = ~hit
    for _ in range(3):
        if not hit.any() or not moving.any():
            break
        move = target - base  # the DOFs that hit a breakpoint stop on it; the others are solved again
        mv, fixed = np.flatnonzero(moving), np.flatnonzero(~moving)
        move[mv] = np.linalg.solve(a[np.ix_(mv, mv)], -g_free[mv] - a[np.ix_(mv, fixed)] @ move[fixed])
        target = np.minimum(np.maximum(base + move, lo), hi)
        hit = moving & (target != base + move)
        moving &= ~hit
    move = target - base
    if everything:
        return target, move, truncated
    trial = x.copy()
    trial[free] = target
    return trial, move, truncated


def solve_fast(
    problem: IKProblem, start: Array, settings: FastSettings | None = None
) -> tuple[Array, float, int, int, bool]:
    """Minimise `problem.cost` from `start`; returns (phi, cost, iterations, evaluations, converged)."""
    s = settings or FastSettings()
    newton = s.hessian == "newton"
    bps = _breakpoints(problem)
    x = problem.clip(start)
    fx, g_outer, hess = problem.derivatives(x, newton=newton)
    evaluations = 1
    lam, nu = s.lambda_start, 2.0
    for iteration in range(1, s.max_iterations + 1):
        g, extra, at_kink = _kink_sides(problem, x, g_outer)
        held = ((x <= problem.lo) & (g > 0)) | ((x >= problem.hi) & (g < 0)) | at_kink
        free = np.flatnonzero(problem.active & ~held)
        if free.size == 0 or np.max(np.abs(g[free])) <= s.gtol:
            return x, fx, iteration - 1, evaluations, True
        h = hess.copy() if free.size == hess.shape[0] else hess[np.ix_(free, free)]
        diag = np.arange(len(free))
        h[diag, diag] += extra[free]
        scale = np.maximum(np.abs(h[diag, diag]), 1e-9)
        g_free = g[free]
        below, above = _piece(x, bps)
        first = True
        while True:
            a = h.copy()
            a[diag, diag] += lam * scale
            try:
                trial, move, truncated = _trial(x, g_free, a, free, below, above)
            except np.linalg.LinAlgError:
                trial = None
            if trial is not None:
                predicted = -(g_free @ move + 0.5 * move @ h @ move)  # the undamped model's decrease
                # A nearly undamped full step that would gain nothing: we are there (no evaluation).
                if first and lam <= 1e-2 and not truncated and predicted <= s.ftol * max(abs(fx), 1.0):
                    return x, fx, iteration, evaluations, True
                # Warm-started steps are nearly always accepted: evaluate the derivatives with the cost.
                f_trial, g_trial, h_trial = problem.derivatives(trial, newton=newton)
                evaluations += 1
                if f_trial < fx:
                    break
            first = False
            lam, nu = lam * nu, nu * 2.0  # Nielsen (1999): grow fast after repeated failures
            if lam > s.lambda_max:  # no decrease even for a tiny gradient step: converged
                return x, fx, iteration, evaluations, True
        rho = float((fx - f_trial) / predicted) if predicted > 0 else 1.0
        lam, nu = lam * max(0.01, 1.0 - (2.0 * rho - 1.0) ** 3), 2.0  # Nielsen, faster shrinking
        decrease = fx - f_trial
        x, fx, g_outer, hess = trial, f_trial, g_trial, h_trial
        # A step cut short at a breakpoint says nothing about convergence: only a full step does.
        if not truncated and (decrease <= s.ftol * max(abs(fx), 1.0) or float(np.max(np.abs(move))) <= s.xtol_rad):
            return x, fx, iteration, evaluations, True
    return x, fx, s.max_iterations, evaluations, False
