"""`authoring fk --model MODEL POSE.json`: world positions of the model's tips for a pose.

POSE.json (metres, radians, quaternion [w, x, y, z]; root optional, missing DOFs at rest):

    {"root": {"position": [x, y, z], "quaternion": [w, x, y, z]}, "dofs": {"name": radians, ...}}

Prints {"model", "tips": {tip: [x, y, z]}} (with --nodes also every node's world position and
orientation). DOF values outside the model's limits are refused.
"""

from __future__ import annotations

import argparse
from typing import Any

from authoring.commands.model import MODEL_HELP
from authoring.errors import ModelError
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.model import Model, Pose, pose_from_json
from authoring.model.rotations import quaternion_from_matrix
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import read_json


def fk_json(model: Model, pose: Pose, *, nodes: bool = False) -> dict[str, Any]:
    kin = Kinematics(model)
    world = kin.world(pose.dofs_rad, pose.world_from_model())[0]
    index = {n: i for i, n in enumerate(kin.node_names)}
    out: dict[str, Any] = {
        "model": model.name,
        "tips": {t: world[index[t], :3, 3].tolist() for t in model.tips},
    }
    if nodes:
        out["nodes"] = {
            n: {"position": world[i, :3, 3].tolist(), "quaternion": quaternion_from_matrix(world[i, :3, :3]).tolist()}
            for i, n in enumerate(kin.node_names)
        }
    return out


def _run(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    pose = pose_from_json(model, read_json(args.pose, "pose file", error=ModelError), what=f"pose {args.pose!r}")
    print_result(args, fk_json(model, pose, nodes=args.nodes))
    return 0


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "fk",
        help="forward kinematics: tip positions of a pose",
        description=__doc__,
        examples=[
            "authoring fk --model hand-right pose0.json",
            "authoring fk --model hand-right pose0.json --nodes --json",
        ],
    )
    parser.add_argument("--model", required=True, metavar="MODEL", help=MODEL_HELP)
    parser.add_argument("pose", metavar="POSE.json", help="the pose ('-' reads standard input)")
    parser.add_argument("--nodes", action="store_true", help="also print every node's world position and quaternion")
    add_json_option(parser)
    parser.set_defaults(func=_run)
