"""`authoring ik --model MODEL GOALS.json`: joint values that bring tips to goals (paper eq. 2-3).

GOALS.json (metres, radians, quaternion [w, x, y, z]):

    {"root": {"position": [x, y, z], "quaternion": [w, x, y, z]},
     "goals": {"r_index_distal_tip": [x, y, z], ...},
     "start": {"dof name": radians, ...}}

The root (the animator's wrist pose) is fixed; the solver sets the DOFs, starting from `start`
(missing DOFs, or no start: the rest pose). Goals may name any subset of the tips. Prints {"model",
"solver", "dofs", "tips", "cost", "terms", "residual_m", "iterations", "evaluations", "converged",
"seconds"}; --out also writes the solved pose as POSE.json for `authoring fk` / `animate key`.
The cost is dimensionless: tip error in units of --length-m, the barrier, and the rest prior.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from typing import Any

import numpy as np

from authoring.commands.fk import fk_json
from authoring.commands.model import MODEL_HELP
from authoring.errors import ModelError
from authoring.ik.cost import CostParams, IKProblem
from authoring.ik.solve import SOLVERS, IKResult, solve
from authoring.model.library import load_model
from authoring.model.model import MAX_POSITION_M, Model, Pose, dofs_from_json, pose_to_json, root_from_json
from authoring.model.rotations import rigid_transform
from protocol.schema import show_value
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import read_json, write_json


def problem_from_json(
    model: Model, data: Any, params: CostParams, *, what: str, active: list[str] | None = None
) -> tuple[IKProblem, np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """The IKProblem, start vector and root of a GOALS.json document."""
    if not isinstance(data, Mapping):
        raise ModelError(f"{what}: expected a JSON object with root, goals and start")
    unknown = sorted(set(data) - {"root", "goals", "start"})
    if unknown:
        raise ModelError(f"{what}: unknown key {unknown[0]!r}; allowed keys are root, goals, start")
    goals = data.get("goals")
    if not isinstance(goals, Mapping) or not goals:
        raise ModelError(
            f"{what}: goals: expected an object of tip name -> [x, y, z] metres; tips are {', '.join(model.tips)}"
        )
    parsed = {}
    for tip, xyz in goals.items():
        numbers = isinstance(xyz, list) and all(isinstance(v, int | float) and not isinstance(v, bool) for v in xyz)
        if not numbers or len(xyz) != 3 or not all(abs(v) <= MAX_POSITION_M for v in xyz):
            raise ModelError(
                f"{what}: goal {tip!r} = {show_value(xyz)}: expected [x, y, z] in metres, each within +-{MAX_POSITION_M:g}"
            )
        parsed[tip] = np.array(xyz, dtype=np.float64)
    position, quat = root_from_json(data.get("root"), what=f"{what}.root")
    start = dofs_from_json(model, data.get("start"), what=f"{what}.start")
    problem = IKProblem(model, parsed, world_from_model=rigid_transform(position, quat), params=params, active=active)
    return problem, start, (position, quat)


def result_json(model: Model, result: IKResult, root: tuple[np.ndarray, np.ndarray]) -> dict[str, Any]:
    pose = Pose(position_m=root[0], quaternion_wxyz=root[1], dofs_rad=result.dofs_rad)
    return {
        "model": model.name,
        "solver": result.solver,
        "dofs": result.dofs(model.dofs.names),
        "tips": fk_json(model, pose)["tips"],
        "cost": result.cost,
        "terms": result.terms,
        "residual_m": result.residual_m,
        "iterations": result.iterations,
        "evaluations": result.evaluations,
        "converged": result.converged,
        "seconds": result.seconds,
    }


def add_cost_arguments(parser: argparse.ArgumentParser) -> None:
    d = CostParams()
    add = parser.add_argument
    add(
        "--length-m", type=float, default=d.length_m, help=f"reference length of the tip error (default {d.length_m} m)"
    )
    add(
        "--delta-rad",
        type=float,
        default=d.delta_rad,
        help=f"barrier onset from a limit (default {d.delta_rad:.5f} rad)",
    )
    add("--alpha-rad", type=float, default=d.alpha_rad, help=f"barrier linear zone (default {d.alpha_rad:.5f} rad)")
    add("--prior-weight", type=float, default=d.prior_weight, help="weight of the rest prior (0: none; default 1)")
    add("--solver", choices=SOLVERS, default="fast", help="fast (damped Newton, default) or paper (gradient descent)")


def cost_params(args: argparse.Namespace) -> CostParams:
    return CostParams(
        length_m=args.length_m, delta_rad=args.delta_rad, alpha_rad=args.alpha_rad, prior_weight=args.prior_weight
    )


def _run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    active = None
    if args.lock:
        unknown = sorted(set(args.lock) - set(model.dofs.names))
        if unknown:
            raise ModelError(
                f"--lock {unknown[0]!r}: not a dof of {model.name!r}; dofs are {', '.join(model.dofs.names)}"
            )
        active = [n for n in model.dofs.names if n not in set(args.lock)]
    problem, start, root = problem_from_json(
        model,
        read_json(args.goals, "goals file", error=ModelError),
        cost_params(args),
        what=f"goals {args.goals!r}",
        active=active,
    )
    result = solve(problem, solver=args.solver, start=start)
    out = result_json(model, result, root)
    if args.out:
        solved = Pose(position_m=root[0], quaternion_wxyz=root[1], dofs_rad=result.dofs_rad)
        write_json(args.out, pose_to_json(model, solved), "pose", error=ModelError)
    print_result(args, out)
    return 0


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "ik",
        help="inverse kinematics: DOFs that bring tips to goals",
        description=__doc__,
        examples=[
            "authoring ik --model hand-right goals.json --out pose0.json",
            "authoring ik --model hand-right goals.json --lock r_thumb_flexion1 --solver paper --json",
        ],
    )
    parser.add_argument("--model", required=True, metavar="MODEL", help=MODEL_HELP)
    parser.add_argument("goals", metavar="GOALS.json", help="root, goals and optional start ('-' reads standard input)")
    parser.add_argument("--out", metavar="POSE.json", help="also write the solved pose here")
    parser.add_argument(
        "--lock", action="append", metavar="DOF", default=[], help="keep this DOF at its start value (repeatable)"
    )
    add_cost_arguments(parser)
    add_json_option(parser)
    parser.set_defaults(func=_run)
