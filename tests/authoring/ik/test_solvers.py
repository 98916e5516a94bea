"""Both IK solvers: reachable goals, unreachable ones, agreement on the cost, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import ModelError
from authoring.ik import CostParams, IKProblem, solve
from authoring.ik.paper import PaperSettings, bracket, golden
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform

INDEX = ["r_index_pivot1", "r_index_flexion1", "r_index_flexion2", "r_index_flexion3"]
BEND = ["r_index_flexion1", "r_index_flexion2"]  # a well-conditioned problem the paper's solver finishes quickly


def reachable_goals(
    seed: int, root: np.ndarray | None = None, only: list[str] | None = None
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Tip positions of a random pose away from the barrier (varying only `only` DOFs if given)."""
    hand = load_model("hand-right")
    lo, hi = hand.dofs.limits()
    delta = CostParams().delta_rad
    q = np.random.default_rng(seed).uniform(lo + delta, hi - delta)
    if only is not None:
        keep = np.array([n not in only for n in hand.dofs.names])
        q[keep] = hand.dofs.rest()[keep]
    tips = Kinematics(hand).tips(q, root)[0]
    return dict(zip(hand.tips, tips, strict=True)), q


def test_golden_section_finds_the_minimum_of_a_parabola() -> None:
    calls: list[float] = []

    def f(x: float) -> float:
        calls.append(x)
        return (x - 2.5) ** 2 + 1.0

    a, b, c, fa, fb, fc = bracket(f, 0.0, 0.1)
    assert min(a, c) < 2.5 < max(a, c) and fb <= min(fa, fc)
    x, fx = golden(f, a, b, c, fb, 1e-8)
    assert x == pytest.approx(2.5, abs=1e-6) and fx == pytest.approx(1.0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fast_solver_reaches_reachable_goals(seed: int) -> None:
    root = rigid_transform([0.2, -0.1, 0.6], [0.8, 0.2, -0.4, 0.3])
    goals, _ = reachable_goals(seed, root)
    problem = IKProblem(load_model("hand-right"), goals, world_from_model=root, params=CostParams(prior_weight=0.0))
    result = solve(problem, solver="fast")
    assert result.converged
    assert max(result.residual_m.values()) < 1e-6  # residual -> 0 without the prior
    assert result.cost < 1e-6


def test_with_the_prior_the_tips_still_land_close() -> None:
    goals, _ = reachable_goals(4)
    result = solve(IKProblem(load_model("hand-right"), goals), solver="fast")
    assert max(result.residual_m.values()) < 0.006
    assert result.terms["prior"] > 0


def test_paper_solver_reaches_a_reachable_goal() -> None:
    hand = load_model("hand-right")
    goals, _ = reachable_goals(5, only=INDEX)
    problem = IKProblem(
        hand, {"r_index_distal_tip": goals["r_index_distal_tip"]}, active=INDEX, params=CostParams(prior_weight=0.0)
    )
    result = solve(problem, solver="paper")
    assert result.converged
    assert result.residual_m["r_index_distal_tip"] < 2e-4


@pytest.mark.parametrize("solver", ["fast", "paper"])
def test_unreachable_goals_leave_every_joint_within_its_limits(solver: str) -> None:
    hand = load_model("hand-right")
    far = {"r_index_distal_tip": [0.5, -0.3, 0.4], "r_thumb_distal_tip": [-0.4, 0.6, -0.2]}
    problem = IKProblem(hand, far, active=INDEX + ["r_thumb_flexion1", "r_thumb_pivot1", "r_wrist_flexion"])
    result = solve(problem, solver=solver, settings=PaperSettings(max_iterations=200) if solver == "paper" else None)  # type: ignore[arg-type]
    lo, hi = hand.dofs.limits()
    assert np.all(result.dofs_rad >= lo) and np.all(result.dofs_rad <= hi)
    assert np.any(np.isclose(result.dofs_rad, lo) | np.isclose(result.dofs_rad, hi))  # pulled onto a limit
    assert np.isfinite(result.cost)


def test_both_solvers_minimise_the_same_cost_and_agree() -> None:
    hand = load_model("hand-right")
    goals, _ = reachable_goals(6, only=BEND)
    goal = {"r_index_distal_tip": goals["r_index_distal_tip"] + [0.002, -0.001, 0.002]}  # off the reachable plane
    problem = IKProblem(hand, goal, active=BEND)
    fast = solve(problem, solver="fast")
    paper = solve(problem, solver="paper")
    for r in (fast, paper):
        assert r.converged
        assert r.cost == problem.cost(r.dofs_rad)  # the reported cost is the problem's cost
    assert paper.cost == pytest.approx(fast.cost, rel=1e-7)  # both stop within ~1e-8 relative
    np.testing.assert_allclose(paper.dofs_rad, fast.dofs_rad, atol=1e-4)


def test_on_the_whole_hand_the_fast_solver_ends_no_higher() -> None:
    hand = load_model("hand-right")
    goals, _ = reachable_goals(10)
    noisy = {t: p + np.random.default_rng(1).normal(0, 0.002, 3) for t, p in goals.items()}
    problem = IKProblem(hand, noisy)
    fast = solve(problem, solver="fast")
    paper = solve(problem, solver="paper", settings=PaperSettings(max_iterations=40))
    assert fast.cost <= paper.cost * (1 + 1e-9)


def test_numeric_gradient_option_gives_the_same_answer() -> None:
    hand = load_model("hand-right")
    goals, _ = reachable_goals(7, only=BEND)
    problem = IKProblem(hand, {"r_index_distal_tip": goals["r_index_distal_tip"] + 0.001}, active=BEND)
    a = solve(problem, solver="paper")
    b = solve(problem, solver="paper", settings=PaperSettings(gradient="numeric"))
    assert b.cost == pytest.approx(a.cost, rel=1e-6)
    assert b.evaluations > a.evaluations  # each numeric gradient costs 2 evaluations per DOF


@pytest.mark.parametrize("solver", ["fast", "paper"])
def test_solving_is_deterministic(solver: str) -> None:
    hand = load_model("hand-right")
    goals, _ = reachable_goals(8, only=INDEX)
    problem = IKProblem(hand, {"r_index_distal_tip": goals["r_index_distal_tip"]}, active=INDEX)
    settings = PaperSettings(max_iterations=60) if solver == "paper" else None
    a = solve(problem, solver=solver, settings=settings)  # type: ignore[arg-type]
    b = solve(problem, solver=solver, settings=settings)  # type: ignore[arg-type]
    np.testing.assert_array_equal(a.dofs_rad, b.dofs_rad)
    assert (a.cost, a.iterations, a.evaluations) == (b.cost, b.iterations, b.evaluations)


def test_locked_dofs_keep_their_start_values() -> None:
    hand = load_model("hand-right")
    goals, truth = reachable_goals(9)
    start = hand.dofs.rest()
    start[hand.dofs.index("r_wrist_flexion")] = 0.3
    problem = IKProblem(hand, goals, active=[n for n in hand.dofs.names if n != "r_wrist_flexion"])
    result = solve(problem, start=start)
    assert result.dofs_rad[hand.dofs.index("r_wrist_flexion")] == 0.3


def test_solve_refuses_bad_requests() -> None:
    hand = load_model("hand-right")
    problem = IKProblem(hand, {"r_index_distal_tip": [0.03, 0.15, 0.05]})
    with pytest.raises(ModelError, match="solver 'newton': expected one of fast, paper"):
        solve(problem, solver="newton")  # type: ignore[arg-type]
    with pytest.raises(ModelError, match="start: expected 25 finite radians"):
        solve(problem, start=np.zeros(3))
    with pytest.raises(ModelError, match="the paper solver takes PaperSettings"):
        from authoring.ik.fast import FastSettings

        solve(problem, solver="paper", settings=FastSettings())
