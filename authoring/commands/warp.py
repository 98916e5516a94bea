"""`authoring warp time|motion`: re-time an animation or displace some of its DOFs.

    warp time ANIM.json --scale 1.5 --out OUT.json           play 1.5x longer (whole frames, same fps)
    warp time ANIM.json --curve 0:0,1:0.2,2:1.96 --out ...    warp curve NEW_S:OLD_S, monotone
    warp motion ANIM.json --dof r_index_flexion1 --offset 0.2:0 --offset 0.5:0.3 --offset 0.8:0 --out ...

Time warps keep the frame rate and end exactly on a frame; the report gives the frame counts, the
scale applied and the speed range (old seconds per new second). Motion warping adds a smooth
displacement (radians) through the given TIME_S:OFFSET_RAD points to each --dof; with --model the
result is clamped to that model's limits and the clamped frames are reported.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
from typing import Any

from authoring.animation.io import load_animation, save_animation
from authoring.animation.warp import motion_warp, parse_points, scale_time, warp_time
from authoring.commands.model import MODEL_HELP
from authoring.errors import AnimationError
from authoring.model.library import load_model
from protocol.util.command_line import add_actions, add_command, add_json_option, print_result


def _time(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    if (args.scale is None) == (args.curve is None):
        raise AnimationError("warp time: give exactly one of --scale or --curve")
    if args.scale is not None:
        out, report = scale_time(anim, args.scale)
    else:
        out, report = warp_time(
            anim, parse_points(args.curve, "--curve"), curve="linear" if args.linear else "monotone-cubic"
        )
    save_animation(out, args.out)
    print_result(args, {"out": args.out, **asdict(report)})
    return 0


def _motion(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    if not args.offset:
        raise AnimationError("warp motion: give at least one --offset TIME_S:OFFSET_RAD")
    points = [p for text in args.offset for p in parse_points(text, "--offset")]
    model = load_model(args.model) if args.model else None
    out, report = motion_warp(anim, args.dof, points, model=model)
    save_animation(out, args.out)
    print_result(args, {"out": args.out, **asdict(report), "dofs": list(report.dofs)})
    return 0


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "warp",
        help="time warping (scale, curves) and motion warping (displacements)",
        description=__doc__,
        examples=[
            "authoring warp time grasp.anim.json --scale 2 --out slow.anim.json",
            "authoring warp motion grasp.anim.json --dof r_index_flexion1 --offset 0.24:-0.2 --model hand-right --out wide.anim.json",
        ],
    )
    sub = add_actions(parser, dest="warp_command")
    p = add_command(
        sub,
        "time",
        help="global time scale or a monotone warp curve",
        examples=[
            "authoring warp time grasp.anim.json --scale 2 --out slow.anim.json          # half speed",
            "authoring warp time grasp.anim.json --curve 0:0,1:0.2,2:1.96 --out late.anim.json",
        ],
    )
    p.add_argument("animation", metavar="ANIM.json")
    p.add_argument("--scale", type=float, help="duration factor (2 = half speed)")
    p.add_argument("--curve", metavar="NEW:OLD,...", help="warp curve points, new seconds : old seconds, from 0:...")
    p.add_argument("--linear", action="store_true", help="straight lines between curve points (default monotone cubic)")
    p.add_argument("--out", required=True, metavar="OUT.json")
    add_json_option(p)
    p.set_defaults(action=_time)
    p = add_command(
        sub,
        "motion",
        help="add a smooth displacement curve to DOFs (Witkin & Popovic)",
        examples=[
            "authoring warp motion grasp.anim.json --dof r_index_flexion1 --offset 0.1:0 --offset 0.24:-0.2 --offset 0.4:0 \\",
            "    --model hand-right --out wide.anim.json",
        ],
    )
    p.add_argument("animation", metavar="ANIM.json")
    p.add_argument("--dof", action="append", required=True, metavar="NAME", help="DOF to displace (repeatable)")
    p.add_argument("--offset", action="append", metavar="TIME_S:OFFSET_RAD", help="displacement point (repeatable)")
    p.add_argument("--model", metavar="MODEL", help=f"clamp to this model's limits; {MODEL_HELP}")
    p.add_argument("--out", required=True, metavar="OUT.json")
    add_json_option(p)
    p.set_defaults(action=_motion)
