"""Inverse kinematics: the paper's cost (eq. 2 with the barrier of eq. 3) and two solvers for it.

`IKProblem` holds the cost of one frame (goals, root pose, parameters); `solve(problem, solver=...)`
runs the paper's gradient descent with golden-section line search (`"paper"`, the reference) or the
damped Gauss-Newton solver (`"fast"`). Both minimise the same `IKProblem.cost` inside the DOF limits.
"""

from authoring.ik.cost import CostParams, IKProblem, barrier
from authoring.ik.solve import SOLVERS, IKResult, solve

__all__ = ["SOLVERS", "CostParams", "IKProblem", "IKResult", "barrier", "solve"]
