"""`authoring keyframes ACTION PROJECT.json`: the project's key-framed animation, edited at movie frames.

    model     choose the model the keys pose (a built-in name or a model file)
    key       key every DOF and the root at --frame: from --pose POSE.json, else the pose the
              animation has there (after `solve`, the solved one); --dof NAME keys that one alone
    interpolate  a DOF track's interpolation (step, linear, catmull-rom, kochanek-bartels) and its
              --tension, --continuity, --bias (every key's); with --frame F (repeated), the values
              given are set at those keys alone, the others keeping theirs
    unkey     delete the key at --frame of every track, or of one (--dof NAME, --dof root)
    move      move the key at --frame (of every track, or of --dof) to --to
    pose      the pose at --frame (POSE.json with --out), for `authoring fk`, `ik` or editing
    snap      tie a model tip to a tracked feature (its 3D spline gives the tip's goal each frame),
              or --clear it
    solve     inverse technique: the DOFs that bring the snapped tips to their goals at --frame,
              under the animation's root there (the fast IK solver); --key keys the result
    ik        the live IK's settings: --lock / --unlock DOFs (kept as they are), the cost's
              --prior-weight and --length-mm (its reference length); solve and the workbench use them
    warp      play the animation --scale times longer (whole frames at the same fps)
    retarget  the keys onto another model with the same DOF names (--rename-prefix r_:l_)

Keys live in the project file (see `authoring.workbench.animation_section`); frame k is at k / fps of the source
movie. `authoring project scene` then writes a scene to render them over the movie. These are the
workbench's pose-mode and timeline actions as commands.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from authoring import project as projects
from authoring.animation.interpolate import INTERPOLATIONS
from authoring.animation.io import track_to_json
from authoring.animation.tracks import TCB
from authoring.commands.model import MODEL_HELP
from authoring.errors import AnimationError, ModelError
from authoring.model.model import Model, Pose, pose_from_json, pose_to_json
from authoring.workbench import curve_edits, posing
from authoring.workbench.animation_section import ROOT, key_times, section_of
from protocol.util.command_line import add_actions, add_command, add_json_option, print_result
from protocol.util.json_files import read_json, write_json

__all__ = ["register"]


def _load(args: argparse.Namespace) -> tuple[projects.Project, Model]:
    project = projects.load(args.project)
    return project, posing.model_of(project, args.project)


def _save(project: projects.Project, args: argparse.Namespace) -> None:
    projects.save(project, args.project)


def _times(project: projects.Project) -> list[float]:
    return sorted({t for times in key_times(section_of(project).animation).values() for t in times})


def _model(args: argparse.Namespace) -> int:
    project, _ = projects.load_or_new(args.project)
    _save(posing.with_model(project, args.model, args.project), args)
    print_result(args, {"model": args.model})
    return 0


def _pose_arg(args: argparse.Namespace, project: projects.Project, model: Model) -> Pose:
    if args.pose is None:
        return posing.pose_at(project, model, args.frame)
    return pose_from_json(model, read_json(args.pose, "pose file", error=ModelError), what=f"pose {args.pose!r}")


def _key(args: argparse.Namespace) -> int:
    project, model = _load(args)
    pose = _pose_arg(args, project, model)
    if args.dof is not None:
        project = posing.key_channel(project, model, args.frame, pose, args.dof)
    else:
        project = posing.set_key(project, model, args.frame, pose, root=not args.no_root)
    _save(project, args)
    print_result(args, {"frame": args.frame, "key_times_s": _times(project)})
    return 0


def _interpolate(args: argparse.Namespace) -> int:
    given = {name: getattr(args, name) for name in TCB if getattr(args, name) is not None}
    if args.frame:
        if args.kind != "kochanek-bartels" or not given:
            raise AnimationError(f"keyframes interpolate --frame {args.frame[0]}: per-key values need --kind "
                                 "kochanek-bartels and one or more of --tension, --continuity, --bias")  # fmt: skip
        project = curve_edits.set_parameters(projects.load(args.project), args.dof, args.frame, **given)
    else:
        project = posing.interpolate(projects.load(args.project), args.dof, args.kind, **given)
    _save(project, args)
    track = track_to_json(section_of(project).animation.dofs[args.dof])  # type: ignore[union-attr]
    print_result(args, {"dof": args.dof, **{k: track[k] for k in ("interpolation", *TCB)}})
    return 0


def _unkey(args: argparse.Namespace) -> int:
    project = posing.delete_key(projects.load(args.project), args.frame, args.dof)
    _save(project, args)
    print_result(args, {"key_times_s": _times(project)})
    return 0


def _move(args: argparse.Namespace) -> int:
    project = posing.move_key(projects.load(args.project), args.frame, args.to, args.dof)
    _save(project, args)
    print_result(args, {"key_times_s": _times(project)})
    return 0


def _pose(args: argparse.Namespace) -> int:
    project, model = _load(args)
    pose = posing.pose_at(project, model, args.frame)
    data = pose_to_json(model, pose)
    if args.out:
        write_json(args.out, data, "pose", error=ModelError)
    print_result(args, data)
    return 0


def _snap(args: argparse.Namespace) -> int:
    project, model = _load(args)
    if (args.feature is None) == (not args.clear):
        raise AnimationError(f"keyframes snap {args.tip}: give a FEATURE, or --clear to release the tip")
    project = posing.snap(project, model, args.tip, None if args.clear else args.feature)
    _save(project, args)
    print_result(args, {"snaps": dict(section_of(project).snaps)})
    return 0


def _solve(args: argparse.Namespace) -> int:
    project, model = _load(args)
    goals = posing.goals_at(project, args.frame)
    if not goals:
        raise AnimationError(
            f"keyframes solve --frame {args.frame}: no goals: snap tips to features (keyframes snap) that have 3D points "
            "(marked in both eyes, both cameras calibrated)"
        )
    start = posing.pose_at(project, model, args.frame)
    pose, result = posing.solve_in(project, model, start, goals, locked=args.lock)
    assert result is not None
    if args.key:
        project = posing.set_key(project, model, args.frame, pose)
        _save(project, args)
    print_result(args, {"frame": args.frame, "cost": result.cost, "residual_m": result.residual_m, "converged": result.converged,
                 "keyed": bool(args.key), "dofs": result.dofs(model.dofs.names)})  # fmt: skip
    return 0


def _ik(args: argparse.Namespace) -> int:
    project, model = _load(args)
    for dof, locked in [*((d, True) for d in args.lock), *((d, False) for d in args.unlock)]:
        project = posing.lock(project, model, dof, locked)
    params = {"prior_weight": args.prior_weight, "length_m": None if args.length_mm is None else args.length_mm / 1000}
    project = posing.with_ik(project, **{k: v for k, v in params.items() if v is not None})
    _save(project, args)
    section = section_of(project)
    print_result(args, {"locks": list(section.locks), "ik": dict(section.ik)})
    return 0


def _warp(args: argparse.Namespace) -> int:
    project, report = posing.warp_keys(projects.load(args.project), args.scale)
    _save(project, args)
    print_result(args, asdict(report))
    return 0


def _retarget(args: argparse.Namespace) -> int:
    rename = None
    if args.rename_prefix:
        old, sep, new = args.rename_prefix.partition(":")
        if not sep:
            raise AnimationError(f"--rename-prefix {args.rename_prefix!r}: expected OLD:NEW, e.g. r_:l_")
        rename = (old, new)
    project, report = posing.retarget_keys(projects.load(args.project), args.model, args.project, rename_prefix=rename)
    _save(project, args)
    print_result(args, {"target": report.target, "mapped": len(report.mapped), "missing": list(report.missing),
                 "extra": list(report.extra), "clamped": [c.dof for c in report.clamped]})  # fmt: skip
    return 0


def _frame_parser(
    sub: Any, name: str, help_text: str, action: Any, *, examples: Sequence[str]
) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = add_command(sub, name, help=help_text, examples=examples)
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--frame", type=int, required=True, help="a frame of the source movie (0-based)")
    p.set_defaults(action=action)
    add_json_option(p)
    return p


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "keyframes",
        help="a project's key-framed animation: key, unkey, move, solve, warp, retarget",
        description=__doc__,
        examples=[
            "authoring keyframes model grasp.project.json hand-right",
            "authoring keyframes key grasp.project.json --frame 0",
            "authoring keyframes solve grasp.project.json --frame 12 --key",
        ],
    )
    sub = add_actions(parser, dest="keys_command")
    p = add_command(
        sub,
        "model",
        help="choose the model the keys pose",
        examples=["authoring keyframes model grasp.project.json hand-right"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("model", metavar="MODEL", help=MODEL_HELP)
    p.set_defaults(action=_model)
    add_json_option(p)
    p = _frame_parser(
        sub,
        "key",
        "key every DOF and the root at a frame",
        _key,
        examples=[
            "authoring keyframes key grasp.project.json --frame 0",
            "authoring keyframes key grasp.project.json --frame 24 --pose pose24.json --no-root",
        ],
    )
    p.add_argument("--pose", metavar="POSE.json", help="the pose to key (default: the animation's pose at the frame)")
    p.add_argument("--no-root", action="store_true", help="key the DOFs only, not the root")
    p.add_argument("--dof", metavar="NAME", help=f"key this DOF alone (or {ROOT!r}: the root alone)")
    p = add_command(
        sub,
        "interpolate",
        help="a DOF track's interpolation and tension, continuity, bias",
        examples=[
            "authoring keyframes interpolate grasp.project.json --dof r_index_flexion1 --kind kochanek-bartels --tension 0.5",
            "authoring keyframes interpolate grasp.project.json --dof r_index_flexion1 --kind kochanek-bartels --frame 12 --bias -0.3",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--dof", required=True, metavar="NAME", help="the DOF track")
    p.add_argument("--kind", required=True, choices=INTERPOLATIONS, help="how the track interpolates its keys")
    for name in TCB:
        p.add_argument(
            f"--{name}", type=float, help=f"Kochanek-Bartels {name} in [-1, 1] (default 0; with --frame: kept)"
        )
    p.add_argument("--frame", type=int, action="append", default=[],
                   help="set the values given at the key of this frame alone (repeat it for several keys)")  # fmt: skip
    p.set_defaults(action=_interpolate)
    add_json_option(p)
    p = _frame_parser(
        sub,
        "unkey",
        "delete the key at a frame",
        _unkey,
        examples=[
            "authoring keyframes unkey grasp.project.json --frame 12",
            "authoring keyframes unkey grasp.project.json --frame 12 --dof r_index_flexion1",
        ],
    )
    p.add_argument("--dof", metavar="NAME", help=f"only this track (a DOF name, or {ROOT!r})")
    p = _frame_parser(
        sub,
        "move",
        "move the key at a frame to another",
        _move,
        examples=["authoring keyframes move grasp.project.json --frame 12 --to 16"],
    )
    p.add_argument("--to", type=int, required=True, metavar="FRAME")
    p.add_argument("--dof", metavar="NAME", help=f"only this track (a DOF name, or {ROOT!r})")
    p = _frame_parser(
        sub,
        "pose",
        "the pose at a frame",
        _pose,
        examples=["authoring keyframes pose grasp.project.json --frame 6 --out pose6.json"],
    )
    p.add_argument("--out", metavar="POSE.json", help="also write it here")
    p = add_command(
        sub,
        "snap",
        help="tie a tip to a feature's trajectory, or --clear it",
        examples=[
            "authoring keyframes snap grasp.project.json r_index_distal_tip r_index_distal_tip",
            "authoring keyframes snap grasp.project.json r_thumb_distal_tip --clear",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("tip", metavar="TIP")
    p.add_argument("feature", metavar="FEATURE", nargs="?")
    p.add_argument("--clear", action="store_true")
    p.set_defaults(action=_snap)
    add_json_option(p)
    p = _frame_parser(
        sub,
        "solve",
        "IK of the snapped tips' goals at a frame",
        _solve,
        examples=[
            "authoring keyframes solve grasp.project.json --frame 12 --key",
            "authoring keyframes solve grasp.project.json --frame 12 --lock r_thumb_flexion1 --json",
        ],
    )
    p.add_argument("--key", action="store_true", help="key the solved pose at the frame")
    p.add_argument("--lock", action="append", default=[], metavar="DOF", help="keep this DOF as it is (repeatable)")
    p = add_command(
        sub,
        "ik",
        help="the live IK's locked DOFs and cost parameters",
        examples=[
            "authoring keyframes ik grasp.project.json --lock r_thumb_flexion1",
            "authoring keyframes ik grasp.project.json --unlock r_thumb_flexion1 --prior-weight 0.5 --json",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument(
        "--lock", action="append", default=[], metavar="DOF", help="keep this DOF out of the IK (repeatable)"
    )
    p.add_argument("--unlock", action="append", default=[], metavar="DOF", help="give it back to the IK (repeatable)")
    p.add_argument("--prior-weight", type=float, metavar="W", help="weight of the rest-pose prior (default 1)")
    p.add_argument("--length-mm", type=float, metavar="MM", help="the cost's reference length (default 10 mm)")
    p.set_defaults(action=_ik)
    add_json_option(p)
    p = add_command(
        sub,
        "warp",
        help="play the animation longer or shorter",
        examples=["authoring keyframes warp grasp.project.json --scale 2      # half speed"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--scale", type=float, required=True, help="duration factor (2 = half speed)")
    p.set_defaults(action=_warp)
    add_json_option(p)
    p = add_command(
        sub,
        "retarget",
        help="the keys onto another model, by DOF name",
        examples=["authoring keyframes retarget grasp.project.json --model hand-left --rename-prefix r_:l_"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--model", required=True, metavar="TARGET", help=MODEL_HELP)
    p.add_argument("--rename-prefix", metavar="OLD:NEW", help="rename DOF prefixes first, e.g. r_:l_")
    p.set_defaults(action=_retarget)
    add_json_option(p)
