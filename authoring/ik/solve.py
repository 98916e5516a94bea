"""One entry point for both IK solvers, and the result they report.

`solve(problem, solver="fast" | "paper", start=...)` starts from `start` (radians, model DOF order;
default the rest pose), clipped into the limits, and returns an `IKResult` with the DOFs, the final
cost and its terms, the residual per goal in metres, the iterations and cost evaluations.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from authoring.errors import ModelError
from authoring.ik.cost import IKProblem
from authoring.ik.fast import FastSettings, solve_fast
from authoring.ik.paper import PaperSettings, solve_paper

__all__ = ["SOLVERS", "IKResult", "Solver", "solve"]

Solver = Literal["fast", "paper"]
SOLVERS: tuple[Solver, ...] = ("fast", "paper")


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class IKResult:
    """The solution of one IK problem."""

    solver: Solver
    dofs_rad: NDArray[np.float64]
    cost: float
    terms: dict[str, float]
    residual_m: dict[str, float]
    iterations: int
    evaluations: int
    converged: bool
    seconds: float

    def dofs(self, names: tuple[str, ...]) -> dict[str, float]:
        return {n: float(v) for n, v in zip(names, self.dofs_rad, strict=True)}


def solve(
    problem: IKProblem,
    *,
    solver: Solver = "fast",
    start: ArrayLike | None = None,
    settings: FastSettings | PaperSettings | None = None,
) -> IKResult:
    """Minimise the problem's cost with the chosen solver (see the module docstring)."""
    if solver not in SOLVERS:
        raise ModelError(f"ik solver {solver!r}: expected one of {', '.join(SOLVERS)}")
    x0 = problem.rest.copy() if start is None else np.asarray(start, dtype=np.float64).copy()
    if x0.shape != (problem.n_dofs,) or not np.all(np.isfinite(x0)):
        raise ModelError(f"ik start: expected {problem.n_dofs} finite radians, got shape {x0.shape}")
    t0 = time.perf_counter()
    if solver == "fast":
        if settings is not None and not isinstance(settings, FastSettings):
            raise ModelError("ik: the fast solver takes FastSettings")
        phi, _, iterations, evaluations, converged = solve_fast(problem, x0, settings)
    else:
        if settings is not None and not isinstance(settings, PaperSettings):
            raise ModelError("ik: the paper solver takes PaperSettings")
        phi, _, iterations, evaluations, converged = solve_paper(problem, x0, settings)
    seconds = time.perf_counter() - t0
    # One definition of the reported cost for both solvers (their internal sums may differ by an ulp).
    cost, terms, residual = problem.report(phi)
    return IKResult(
        solver=solver,
        dofs_rad=phi,
        cost=cost,
        terms=terms,
        residual_m={n: float(r) for n, r in zip(problem.goal_names, residual, strict=True)},
        iterations=iterations,
        evaluations=evaluations,
        converged=converged,
        seconds=seconds,
    )
