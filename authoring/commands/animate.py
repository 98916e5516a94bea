"""`authoring animate ACTION`: key-framed animations (JSON: seconds, radians, metres, [w, x, y, z]).

    new       an empty animation (every DOF at rest) of N frames at FPS
    key       add a key of every DOF (and the root) at a time, from a POSE.json (`authoring ik --out`)
    show      tracks, keys and timeline
    sample    poses (and optionally tip positions) at every frame, at the animation's or another fps
    solve     joint keys at chosen frames by IK from 3D feature trajectories (FEATURES.json)
    retarget  the same tracks on another model, by DOF name; reports missing/extra DOFs and clamping
    export    a glTF animation of the model (baked per frame), with --left/--right the two
              calibrated cameras as glTF cameras (intrinsics glTF cannot hold go in their extras)

FEATURES.json: {"fps": 50, "features": {"name": [[x, y, z] or null per frame]},
"tips": {"feature": "tip name"} (default: features named like tips), "root": a pose's root
{"position", "quaternion"} or a list of keys [{"time_s", "position", "quaternion"}] (default identity)}.
`solve` also reads the JSON `authoring features sample --fps FPS --out traj.json` writes (each
feature's samples at whole frames; frames it does not sample have no goal), and `--root ROOT.json`
gives the root (a root or a list of keys, as above) from its own file, e.g. the animator's wrist keys.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from authoring.animation.ik_keyframes import solve_keys
from authoring.animation.interpolate import INTERPOLATIONS
from authoring.animation.io import load_animation, save_animation
from authoring.animation.retarget import prefix_rename, retarget
from authoring.animation.tracks import Animation, RootTrack, frame_count_for
from authoring.commands.animate_export import add_export
from authoring.commands.ik import add_cost_arguments, cost_params
from authoring.commands.model import MODEL_HELP
from authoring.errors import AnimationError, ModelError
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.model import Model, pose_from_json, root_from_json
from authoring.model.rotations import rigid_transform
from protocol.util.command_line import add_actions, add_command, add_json_option, positive_int, print_result
from protocol.util.json_files import read_json, write_json


def animation_summary(anim: Animation) -> dict[str, Any]:
    return {
        "model": anim.model, "fps": anim.fps, "frame_count": anim.frame_count, "duration_s": anim.duration_s,
        "dofs": {n: {"keys": int(t.times_s.size), "interpolation": t.interpolation} for n, t in anim.dofs.items()},
        "root_keys": 0 if anim.root is None else int(anim.root.times_s.size),
    }  # fmt: skip


def _model_for(args: argparse.Namespace, anim: Animation) -> Model:
    return load_model(args.model or anim.model)


def _new(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    if args.frame_count is None and args.duration_s is None:
        raise AnimationError("animate new: give --frame-count or --duration-s")
    frames = args.frame_count if args.frame_count is not None else frame_count_for(args.duration_s, args.fps)
    anim = Animation(model=model.name, fps=args.fps, frame_count=frames)
    save_animation(anim, args.out)
    print_result(
        args,
        {
            "out": args.out,
            "model": model.name,
            "fps": anim.fps,
            "frame_count": frames,
            "duration_s": anim.duration_s,
        },
    )
    return 0


def _key(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    model = _model_for(args, anim)
    data = read_json(args.pose, "pose file", error=ModelError)
    pose = pose_from_json(model, data, what=f"pose {args.pose!r}")
    root = (pose.position_m, pose.quaternion_wxyz) if isinstance(data, dict) and data.get("root") is not None else None
    anim = anim.with_key(model, args.time_s, pose.dofs_rad, root=root, interpolation=args.interpolation)
    out = args.out or args.animation
    save_animation(anim, out)
    keys = sorted({float(t) for track in anim.dofs.values() for t in track.times_s})
    summary = {"out": out, "time_s": args.time_s, "frame_count": anim.frame_count, "tracks": len(anim.dofs)}
    print_result(args, {**summary, "key_times_s": keys})
    return 0


def _show(args: argparse.Namespace) -> int:
    summary = animation_summary(load_animation(args.animation))
    if args.json:
        print_result(args, summary)
        return 0
    frames, fps, seconds = summary["frame_count"], summary["fps"], summary["duration_s"]
    print(f"animation for {summary['model']}: {frames} frames at {fps} fps ({seconds:.3f} s)")
    print(f"root keys: {summary['root_keys']}")
    for name, info in summary["dofs"].items():
        print(f"  {name:<24} {info['keys']:>4} keys  {info['interpolation']}")
    return 0


def _sample(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    model = _model_for(args, anim)
    poses = anim.frames(model, args.fps)
    tips = None
    if args.tips:
        tips = Kinematics(model, nodes="tips").tips(
            poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz)
        )
    frames = []
    for i, t in enumerate(poses.times_s):
        frame: dict[str, Any] = {
            "t": float(t),
            "root": {"position": poses.positions_m[i].tolist(), "quaternion": poses.quaternions_wxyz[i].tolist()},
            "dofs": {n: float(v) for n, v in zip(model.dofs.names, poses.dofs_rad[i], strict=True)},
        }
        if tips is not None:
            frame["tips"] = {n: tips[i, k].tolist() for k, n in enumerate(model.tips)}
        frames.append(frame)
    out = {"model": model.name, "fps": args.fps or anim.fps, "frames": frames}
    if args.out:
        write_json(args.out, out, "poses", error=ModelError)
        print_result(args, {"frames": len(frames), "out": args.out})
    else:
        print_result(args, out)
    return 0


def _root_track(data: Any, what: str) -> RootTrack | None:
    if data is None:
        return None
    if isinstance(data, dict):
        position, quat = root_from_json(data, what=what)
        return RootTrack(times_s=np.array([0.0]), positions_m=position[None], quaternions_wxyz=quat[None])
    if not isinstance(data, list) or not data:
        raise AnimationError(f"{what}: expected a root pose or a list of keys with time_s, position, quaternion")
    times, positions, quats = [], [], []
    for i, key in enumerate(data):
        if not isinstance(key, dict) or "time_s" not in key:
            raise AnimationError(f"{what}[{i}]: expected an object with time_s, position, quaternion")
        position, quat = root_from_json({k: v for k, v in key.items() if k != "time_s"}, what=f"{what}[{i}]")
        times.append(float(key["time_s"]))
        positions.append(position)
        quats.append(quat)
    return RootTrack(times_s=np.array(times), positions_m=np.array(positions), quaternions_wxyz=np.array(quats))


def _sampled(raw: dict[str, Any], what: str) -> dict[str, np.ndarray]:
    """(F, 3) per feature from `features sample` JSON: each sample at its frame, NaN where none (F: last + 1)."""
    placed = {}
    for name, traj in raw.items():
        frames = np.asarray(traj["samples"]["frames"], dtype=np.float64)
        xyz = np.asarray(traj["samples"]["xyz_m"], dtype=np.float64).reshape(-1, 3)
        if frames.size != len(xyz) or np.any(frames < 0) or np.any(frames != np.round(frames)):
            raise AnimationError(f"{what}: feature {name!r}: samples at frames {frames[:4].tolist()}...: expected whole, "
                                 "non-negative frames, one xyz each (sample with --sample-frames START:STOP, step 1)")  # fmt: skip
        placed[name] = (frames.astype(np.int64), xyz)
    n_frames = 1 + max(int(at.max(initial=-1)) for at, _ in placed.values())
    features = {}
    for name, (at, xyz) in placed.items():
        array = np.full((n_frames, 3), np.nan)
        array[at] = xyz
        features[name] = array
    return features


def _frames(spec: str, n_frames: int) -> list[int]:
    if spec == "all":
        return list(range(n_frames))
    try:
        return [int(x) for x in spec.split(",") if x.strip()]
    except ValueError as exc:
        raise AnimationError(f"--key-frames {spec!r}: expected 'all' or comma-separated frame numbers") from exc


def _solve(args: argparse.Namespace) -> int:
    model = load_model(args.model)
    data = read_json(args.features, "features file", error=ModelError)
    if not isinstance(data, dict):
        raise AnimationError(f"features {args.features!r}: expected a JSON object with fps and features")
    unknown = sorted(set(data) - {"fps", "features", "tips", "root", "units"})
    if unknown:
        raise AnimationError(
            f"features {args.features!r}: unknown key {unknown[0]!r}; allowed keys are features, fps, root, tips, units"
        )
    raw = data.get("features")
    if not isinstance(raw, dict) or not raw:
        raise AnimationError(
            f"features {args.features!r}: features: expected an object of name -> list of [x, y, z] or null"
        )
    try:
        if all(isinstance(traj, dict) for traj in raw.values()):
            features = _sampled(raw, f"features {args.features!r}")
        else:
            features = {
                name: np.array([[np.nan] * 3 if p is None else p for p in traj], dtype=np.float64)
                for name, traj in raw.items()
            }
    except (TypeError, ValueError, KeyError) as exc:
        raise AnimationError(f"features {args.features!r}: each trajectory must be a list of [x, y, z] or null, "
                             f"or the samples `authoring features sample` writes ({exc!r})") from exc  # fmt: skip
    tips = data.get("tips") or {n: n for n in raw if n in model.tips}
    fps = data.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, int | float):
        raise AnimationError(
            f"features {args.features!r}: fps = {fps!r}: expected a frame rate "
            "(a `features sample` file has one when sampled with --fps)"
        )
    n_frames = len(next(iter(features.values())))
    if args.root is not None:
        root = _root_track(read_json(args.root, "root file", error=ModelError), f"root {args.root!r}")
    else:
        root = _root_track(data.get("root"), f"features {args.features!r} root")
    anim, keyed = solve_keys(
        model, features, tips, fps=float(fps), frames=_frames(args.key_frames, n_frames), root=root, solver=args.solver,
        params=cost_params(args), interpolation=args.interpolation,
    )  # fmt: skip
    save_animation(anim, args.out)
    report = {
        "out": args.out, "keys": len(keyed),
        "frames": [
            {"frame": k.frame, "cost": k.result.cost, "residual_m": k.result.residual_m, "iterations": k.result.iterations}
            for k in keyed
        ],
    }  # fmt: skip
    print_result(args, report)
    return 0


def _retarget(args: argparse.Namespace) -> int:
    anim = load_animation(args.animation)
    target = load_model(args.model)
    rename = None
    if args.rename_prefix:
        old, sep, new = args.rename_prefix.partition(":")
        if not sep:
            raise AnimationError(f"--rename-prefix {args.rename_prefix!r}: expected OLD:NEW, e.g. r_:l_")
        rename = prefix_rename(tuple(anim.dofs), old, new)
    out, report = retarget(anim, target, rename=rename)
    save_animation(out, args.out)
    print_result(
        args,
        {
            "target": report.target,
            "mapped": list(report.mapped),
            "missing": list(report.missing),
            "extra": list(report.extra),
            "clamped": [
                {
                    "dof": c.dof,
                    "keys": c.keys,
                    "max_excess_rad": c.max_excess_rad,
                    "first_s": c.first_s,
                    "last_s": c.last_s,
                }
                for c in report.clamped
            ],
        },
    )
    return 0


def register(subparsers: Any) -> None:
    help_text = "key-framed animations: new, key, show, sample, solve, retarget, export"
    parser = add_command(
        subparsers,
        "animate",
        help=help_text,
        description=__doc__,
        examples=[
            "authoring animate solve features.json --model hand-right --key-frames 0,12,24 --out grasp.anim.json",
            "authoring animate export grasp.anim.json --left left.cam.json --right right.cam.json --out grasp.glb",
        ],
    )
    sub = add_actions(parser, dest="animate_command")
    p = add_command(
        sub,
        "new",
        help="an empty animation (all DOFs at rest)",
        examples=["authoring animate new --model hand-right --fps 50 --frame-count 100 --out grasp.anim.json"],
    )
    p.add_argument("--model", required=True, metavar="MODEL", help=MODEL_HELP)
    p.add_argument("--fps", type=float, required=True, help="frame rate of the timeline")
    p.add_argument("--frame-count", type=positive_int, metavar="N", help="the timeline's length in frames")
    p.add_argument("--duration-s", type=float, help="or: seconds from the first to the last frame")
    p.add_argument("--out", required=True, metavar="ANIM.json")
    add_json_option(p)
    p.set_defaults(action=_new)
    p = add_command(
        sub,
        "key",
        help="add a key of every DOF (and the root) from POSE.json",
        examples=["authoring animate key grasp.anim.json pose0.json --time-s 0 --interpolation linear"],
    )
    p.add_argument("animation", metavar="ANIM.json")
    p.add_argument("pose", metavar="POSE.json", help="a pose ({root, dofs}); 'authoring ik --out' writes one")
    p.add_argument("--time-s", type=float, required=True, help="key time in seconds")
    p.add_argument("--model", metavar="MODEL", help="default: the animation's model")
    p.add_argument("--interpolation", choices=INTERPOLATIONS, default="catmull-rom", help="for new tracks")
    p.add_argument("--out", metavar="OUT.json", help="default: update ANIM.json in place")
    add_json_option(p)
    p.set_defaults(action=_key)
    p = add_command(
        sub, "show", help="tracks, keys and timeline", examples=["authoring animate show grasp.anim.json --json"]
    )
    p.add_argument("animation", metavar="ANIM.json")
    add_json_option(p)
    p.set_defaults(action=_show)
    p = add_command(
        sub,
        "sample",
        help="poses at every frame",
        examples=["authoring animate sample grasp.anim.json --tips --out poses.json"],
    )
    p.add_argument("animation", metavar="ANIM.json")
    p.add_argument("--model", metavar="MODEL", help="default: the animation's model")
    p.add_argument("--fps", type=float, help="sampling rate (default: the animation's)")
    p.add_argument("--tips", action="store_true", help="include tip world positions")
    p.add_argument("--out", metavar="POSES.json", help="write here instead of standard output")
    add_json_option(p)
    p.set_defaults(action=_sample)
    p = add_command(
        sub,
        "solve",
        help="joint keys by IK from feature trajectories",
        examples=[
            "authoring animate solve features.json --model hand-right --key-frames 0,12,24 --out grasp.anim.json"
        ],
    )
    p.add_argument("features", metavar="FEATURES.json")
    p.add_argument("--model", required=True, metavar="MODEL", help=MODEL_HELP)
    p.add_argument(
        "--key-frames", default="all", metavar="N,N,...", help="'all' (default) or comma-separated frame numbers to key"
    )
    p.add_argument("--interpolation", choices=INTERPOLATIONS, default="catmull-rom")
    p.add_argument(
        "--root", metavar="ROOT.json", help="the root pose or keys (the animator's wrist), instead of the file's"
    )
    p.add_argument("--out", required=True, metavar="ANIM.json")
    add_cost_arguments(p)
    add_json_option(p)
    p.set_defaults(action=_solve)
    p = add_command(
        sub,
        "retarget",
        help="the tracks on another model, by DOF name",
        examples=[
            "authoring animate retarget grasp.anim.json --model hand-left --rename-prefix r_:l_ --out left.anim.json"
        ],
    )
    p.add_argument("animation", metavar="ANIM.json")
    p.add_argument("--model", required=True, metavar="TARGET", help=MODEL_HELP)
    p.add_argument("--rename-prefix", metavar="OLD:NEW", help="rename DOF prefixes first, e.g. r_:l_ for a left hand")
    p.add_argument("--out", required=True, metavar="OUT.json")
    add_json_option(p)
    p.set_defaults(action=_retarget)
    add_export(sub)
