"""The paper's solver: steepest descent, each step a line minimisation by golden-section search.

Section 4.3: "A gradient descent algorithm is used to modify the joint angles ... adaptive in the sense
that it computes each descent step using golden search bracketing and line search algorithms [10]"
([10] is Numerical Recipes in C, 2nd ed.). `bracket` is NR's `mnbrak` (golden-ratio expansion with
parabolic extrapolation), `golden` is NR's `golden`, and the loop stops with NR's `frprmn` test on the
relative decrease, `2 |f_new - f_old| <= ftol (|f_new| + |f_old| + eps)`. The descent path is projected
into the DOF limits (`phi(t) = clip(phi + t d)`), and the components of `d` that point out of the box at
a limit are dropped, so the search never leaves the feasible box. The gradient is analytic by default
(the same one the fast solver uses) or central differences (`gradient="numeric"`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from authoring.ik.cost import IKProblem

__all__ = ["PaperSettings", "bracket", "golden", "solve_paper"]

Array = NDArray[np.float64]
GOLD = 1.618034
GLIMIT = 100.0
TINY = 1e-20
R_GOLD = 0.61803399
C_GOLD = 1.0 - R_GOLD


@dataclass(frozen=True, slots=True, kw_only=True)
class PaperSettings:
    """Stopping rules: iterations, NR's relative `ftol`, golden-section `tol`, first trial step (rad)."""

    max_iterations: int = 1000
    ftol: float = 1e-8
    line_tol: float = 1e-4
    first_step_rad: float = 0.05
    gradient: Literal["analytic", "numeric"] = "analytic"


def bracket(f: Callable[[float], float], a: float, b: float) -> tuple[float, float, float, float, float, float]:
    """NR `mnbrak`: points a, b, c with f(b) <= f(a), f(c); returns (a, b, c, fa, fb, fc)."""
    fa, fb = f(a), f(b)
    if fb > fa:
        a, b, fa, fb = b, a, fb, fa
    c = b + GOLD * (b - a)
    fc = f(c)
    while fb > fc:
        r = (b - a) * (fb - fc)
        q = (b - c) * (fb - fa)
        denom = 2.0 * math.copysign(max(abs(q - r), TINY), q - r)
        u = b - ((b - c) * q - (b - a) * r) / denom
        ulim = b + GLIMIT * (c - b)
        if (b - u) * (u - c) > 0.0:
            fu = f(u)
            if fu < fc:
                return b, u, c, fb, fu, fc
            if fu > fb:
                return a, b, u, fa, fb, fu
            u = c + GOLD * (c - b)
            fu = f(u)
        elif (c - u) * (u - ulim) > 0.0:
            fu = f(u)
            if fu < fc:
                b, c, u = c, u, u + GOLD * (u - c)
                fb, fc, fu = fc, fu, f(u)
        elif (u - ulim) * (ulim - c) >= 0.0:
            u = ulim
            fu = f(u)
        else:
            u = c + GOLD * (c - b)
            fu = f(u)
        a, b, c = b, c, u
        fa, fb, fc = fb, fc, fu
    return a, b, c, fa, fb, fc


def golden(f: Callable[[float], float], ax: float, bx: float, cx: float, fb: float, tol: float) -> tuple[float, float]:
    """NR `golden`: the minimum inside the bracket (ax, bx, cx) to relative `tol`; returns (x, f(x))."""
    x0, x3 = ax, cx
    if abs(cx - bx) > abs(bx - ax):
        x1, x2 = bx, bx + C_GOLD * (cx - bx)
        f1, f2 = fb, f(x2)
    else:
        x2, x1 = bx, bx - C_GOLD * (bx - ax)
        f2, f1 = fb, f(x1)
    while abs(x3 - x0) > tol * (abs(x1) + abs(x2)) + TINY:
        if f2 < f1:
            x0, x1, x2 = x1, x2, R_GOLD * x2 + C_GOLD * x3
            f1, f2 = f2, f(x2)
        else:
            x3, x2, x1 = x2, x1, R_GOLD * x1 + C_GOLD * x0
            f2, f1 = f1, f(x1)
    return (x1, f1) if f1 < f2 else (x2, f2)


def solve_paper(
    problem: IKProblem, start: Array, settings: PaperSettings | None = None
) -> tuple[Array, float, int, int, bool]:
    """Minimise `problem.cost` from `start`; returns (phi, cost, iterations, evaluations, converged)."""
    s = settings or PaperSettings()
    x = problem.clip(start)
    evaluations = 0

    def gradient(phi: Array) -> tuple[float, Array]:
        nonlocal evaluations
        if s.gradient == "numeric":
            evaluations += 2 * int(problem.active.sum()) + 1
            return problem.cost(phi), problem.numeric_gradient(phi)
        evaluations += 1
        return problem.cost_and_gradient(phi)

    fx, g = gradient(x)
    step = s.first_step_rad
    for iteration in range(1, s.max_iterations + 1):
        d = -g
        d[((x <= problem.lo) & (d < 0)) | ((x >= problem.hi) & (d > 0)) | ~problem.active] = 0.0
        scale = float(np.max(np.abs(d)))
        if scale == 0.0:
            return x, fx, iteration - 1, evaluations, True
        d = d / scale  # t is then the largest joint change of the step, in radians

        def line(t: float, x: Array = x, d: Array = d) -> float:
            nonlocal evaluations
            evaluations += 1
            return problem.cost(problem.clip(x + t * d))

        a, b, c, _, fb, _ = bracket(line, 0.0, step)
        t, f_new = golden(line, a, b, c, fb, s.line_tol)
        if f_new >= fx:  # no decrease along the steepest descent: a minimum of the projected problem
            return x, fx, iteration, evaluations, True
        step = max(abs(t), 1e-8)  # adaptive: the next bracket starts from the last step length
        x = problem.clip(x + t * d)
        done = 2.0 * abs(fx - f_new) <= s.ftol * (abs(fx) + abs(f_new) + 1e-12)
        fx, g = gradient(x)
        if done:
            return x, fx, iteration, evaluations, True
    return x, fx, s.max_iterations, evaluations, False
