"""The cost of eq. (2): the barrier of eq. (3), the tip and prior terms, and their derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from authoring.errors import ModelError
from authoring.ik.cost import CostParams, IKProblem, barrier
from authoring.model.fk import Kinematics
from authoring.model.library import load_model

LO, HI, DELTA, ALPHA = -0.5, 1.0, 0.2, 0.05


def eq3(phi: float) -> float:
    """Eq. (3) of the paper, case by case, as printed."""
    lo, hi, d, a = LO, HI, DELTA, ALPHA
    if phi < lo + a:
        return -(phi - (lo + a)) / a + math.log(d / a)
    if phi < lo + d:
        return math.log(d / (phi - lo))
    if phi < hi - d:
        return 0.0
    if phi < hi - a:
        return math.log(d / (hi - phi))
    return (phi - (hi - a)) / a + math.log(d / a)


def test_barrier_is_eq3_case_by_case() -> None:
    phis = np.concatenate([np.linspace(LO - 0.3, HI + 0.3, 997), [LO + ALPHA, LO + DELTA, HI - DELTA, HI - ALPHA]])
    value, _, _ = barrier(phis, LO, HI, DELTA, ALPHA)
    np.testing.assert_allclose(value, [eq3(p) for p in phis], rtol=1e-12, atol=1e-12)


def test_barrier_is_c1_at_alpha_and_continuous_at_delta() -> None:
    eps = 1e-9
    for x in (LO + ALPHA, HI - ALPHA):
        v, d1, _ = barrier(np.array([x - eps, x + eps]), LO, HI, DELTA, ALPHA)
        assert v[0] == pytest.approx(v[1], abs=1e-7)
        assert d1[0] == pytest.approx(d1[1], rel=1e-6)
    v, d1, _ = barrier(np.array([LO + DELTA - eps, LO + DELTA + eps]), LO, HI, DELTA, ALPHA)
    assert v[0] == pytest.approx(v[1], abs=1e-7)
    assert d1[0] == pytest.approx(-1 / DELTA, rel=1e-6) and d1[1] == 0.0  # eq. (3)'s slope jump at delta


def test_barrier_derivatives_match_finite_differences() -> None:
    phis = np.array([LO - 0.1, LO + 0.02, LO + 0.1, 0.2, HI - 0.1, HI - 0.02, HI + 0.1])
    _, d1, d2 = barrier(phis, LO, HI, DELTA, ALPHA)
    h = 1e-6
    vp, d1p, _ = barrier(phis + h, LO, HI, DELTA, ALPHA)
    vm, d1m, _ = barrier(phis - h, LO, HI, DELTA, ALPHA)
    np.testing.assert_allclose(d1, (vp - vm) / (2 * h), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(d2, (d1p - d1m) / (2 * h), rtol=1e-5, atol=1e-5)


def test_cost_terms_have_the_documented_units() -> None:
    hand = load_model("hand-right")
    q = hand.dofs.rest()
    tips = Kinematics(hand).tips(q)[0]
    goal = tips[1] + [0.003, -0.004, 0.0]  # 5 mm off
    params = CostParams(length_m=0.01)
    problem = IKProblem(hand, {"r_index_distal_tip": goal}, params=params)
    terms = problem.terms(q)
    assert terms["tips"] == pytest.approx((0.005 / 0.01) ** 2)
    assert terms["prior"] == 0.0 and terms["barrier"] == 0.0  # the rest pose is away from every limit
    q2 = q.copy()
    j = hand.dofs.index("r_index_flexion2")
    q2[j] += hand.dofs.dofs[j].sigma_rad  # one sigma from rest costs one reference length
    assert problem.terms(q2)["prior"] == pytest.approx(1.0)
    off = IKProblem(hand, {"r_index_distal_tip": goal}, params=CostParams(prior_weight=0.0))
    assert off.terms(q2)["prior"] == 0.0
    assert problem.cost(q2) == pytest.approx(sum(problem.terms(q2).values()))


def test_gradient_and_hessian_match_finite_differences() -> None:
    hand = load_model("hand-right")
    rng = np.random.default_rng(4)
    lo, hi = hand.dofs.limits()
    q = lo + (hi - lo) * rng.uniform(0.2, 0.8, len(lo))
    goals = {t: p + rng.normal(0, 0.01, 3) for t, p in zip(hand.tips, Kinematics(hand).tips(q)[0], strict=True)}
    problem = IKProblem(hand, goals)
    q = q + rng.normal(0, 0.05, len(q))
    cost, grad, hess = problem.derivatives(q)
    assert cost == pytest.approx(problem.cost(q))
    np.testing.assert_allclose(grad, problem.numeric_gradient(q), rtol=1e-5, atol=1e-5)
    h = 1e-6
    for j in range(len(q)):
        step = np.zeros_like(q)
        step[j] = h
        numeric = (problem.cost_and_gradient(q + step)[1] - problem.cost_and_gradient(q - step)[1]) / (2 * h)
        np.testing.assert_allclose(hess[:, j], numeric, rtol=1e-4, atol=1e-3)


def test_inactive_dofs_have_no_gradient() -> None:
    hand = load_model("hand-right")
    goal = {"r_index_distal_tip": [0.03, 0.15, 0.05]}
    problem = IKProblem(hand, goal, active=["r_index_flexion1", "r_index_flexion2"])
    _, grad, hess = problem.derivatives(hand.dofs.rest())
    moving = {hand.dofs.index("r_index_flexion1"), hand.dofs.index("r_index_flexion2")}
    assert all(grad[j] == 0.0 for j in range(len(grad)) if j not in moving)
    assert all(grad[j] != 0.0 for j in moving)
    assert np.count_nonzero(hess) == 4


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"length_m": 0.0}, "length_m = 0.0: expected a positive length"),
        ({"delta_rad": 0.01, "alpha_rad": 0.02}, "expected 0 < alpha < delta"),
        ({"prior_weight": -1.0}, "prior_weight = -1.0: expected a finite number >= 0"),
    ],
)
def test_bad_parameters_are_refused(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ModelError, match=message):
        CostParams(**kwargs)


def test_bad_problems_are_refused() -> None:
    hand = load_model("hand-right")
    with pytest.raises(ModelError, match="no goals"):
        IKProblem(hand, {})
    with pytest.raises(ModelError, match="'r_wrist' : not a tip|'r_wrist': not a tip of model 'hand-right'"):
        IKProblem(hand, {"r_wrist": [0, 0, 0]})
    with pytest.raises(ModelError, match="active dof 'elbow'"):
        IKProblem(hand, {"r_index_distal_tip": [0, 0, 0]}, active=["elbow"])
    with pytest.raises(ModelError, match="expected finite"):
        IKProblem(hand, {"r_index_distal_tip": [0, float("nan"), 0]})
