"""`authoring features ...`: mark named features, propagate marks, sample their 3D splines."""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from authoring import project as projects
from authoring.errors import CalibrationError, MovieError, ProjectError, TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.files import read_camera
from authoring.media import open_movie
from authoring.tracking.export import CSV_COLUMNS, write_trajectories
from authoring.tracking.features import feature_points, sample_trajectory
from authoring.tracking.frames import GrayFrameSource, ImageFolderSource
from authoring.tracking.marks import EYES, check_feature_name
from authoring.tracking.spline import SPLINE_KINDS
from protocol.stimulus import LAYOUT_KINDS
from protocol.util.command_line import add_command, add_json_option, print_result
from protocol.util.json_files import read_json

__all__ = ["register", "run"]

_DESCRIPTION = """\
Named features (e.g. index_tip) are marked at (frame, eye, u, v) in a few frames of the stereo movie
and stored in the project file; every frame marked in both eyes gives a 3D point, and an interpolating
spline over time joins them (PCHIP by default: no overshoot between unevenly spaced marks).
Pixels: image origin top-left, v down. Frames: 0-based. 3D: metres in the calibration object's frame.

  mark       add or replace one mark          features mark P.json index_tip --frame 12 --eye left --uv 301.5 122
  unmark     remove marks                     features unmark P.json index_tip --frame 12
  import     add marks from a JSON file       features import P.json marks.json
             ({"marks": [{"feature": ..., "frame": ..., "eye": ..., "uv": [u, v]}, ...]})
  list       features, marks and 3D points    features list P.json
  spline     choose a feature's spline        features spline P.json index_tip pchip
  propagate  track a mark by Lucas-Kanade     features propagate P.json index_tip --from 12 --to 30 \\
                                                  --movie grasp-recording --catalog stimuli
                                              (or --left-frames L/ --right-frames R/)
  sample     sampled trajectories to a file   features sample P.json --sample-frames 0:100 --fps 50 --out traj.csv

Cameras come from the project (authoring calibrate --project P.json --eye left|right) or from
--left/--right CAMERA.json files.
"""


def _add_cameras(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--left", metavar="L.json", help="left camera (default: the project's)")
    parser.add_argument("--right", metavar="R.json", help="right camera (default: the project's)")


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "features",
        help="mark, propagate and sample tracked 3D features",
        description=_DESCRIPTION,
        examples=[
            "authoring features mark grasp.project.json r_index_distal_tip --frame 0 --eye left --uv 412.5 133",
            "authoring features propagate grasp.project.json r_index_distal_tip --from 0 --to 11 --movie take1 --catalog stimuli",
            "authoring features sample grasp.project.json --sample-frames 0:24 --fps 50 --out traj.json",
        ],
    )
    sub = parser.add_subparsers(dest="features_command", metavar="SUBCOMMAND", required=True)

    p = add_command(
        sub,
        "mark",
        help="add or replace a mark (creates the project if missing)",
        examples=[
            "authoring features mark grasp.project.json r_index_distal_tip --frame 0 --eye left --uv 412.5 133",
            "authoring features mark grasp.project.json r_index_distal_tip --frame 0 --eye right --uv 398 131.5",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("feature")
    p.add_argument("--frame", type=int, required=True)
    p.add_argument("--eye", choices=EYES, required=True)
    p.add_argument("--uv", type=float, nargs=2, required=True, metavar=("U", "V"))
    add_json_option(p)

    p = add_command(
        sub,
        "unmark",
        help="remove a feature's marks (all, one frame, or one eye of a frame)",
        examples=[
            "authoring features unmark grasp.project.json r_index_distal_tip                  # every mark",
            "authoring features unmark grasp.project.json r_index_distal_tip --frame 4 --eye left",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("feature")
    p.add_argument("--frame", type=int)
    p.add_argument("--eye", choices=EYES)
    add_json_option(p)

    p = add_command(
        sub,
        "import",
        help="add marks from a JSON file",
        examples=["authoring features import grasp.project.json marks.json"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("marks", metavar="MARKS.json")
    add_json_option(p)

    p = add_command(
        sub,
        "list",
        help="list features, their marks and 3D points",
        examples=[
            "authoring features list grasp.project.json",
            "authoring features list grasp.project.json --left left.cam.json --right right.cam.json --json",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    _add_cameras(p)
    add_json_option(p)

    p = add_command(
        sub,
        "spline",
        help="choose the spline of a feature",
        examples=["authoring features spline grasp.project.json r_index_distal_tip makima"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("feature")
    p.add_argument("kind", choices=SPLINE_KINDS)

    p = add_command(
        sub,
        "propagate",
        help="propagate a mark to later or earlier frames by Lucas-Kanade",
        examples=[
            "authoring features propagate grasp.project.json r_index_distal_tip --from 0 --to 11 --movie take1 --catalog stimuli",
            "authoring features propagate grasp.project.json r_thumb_distal_tip --from 24 --to 12 --movie take1.stim.toml --keep-going",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("feature")
    p.add_argument("--from", dest="start", type=int, required=True, metavar="FRAME", help="a marked frame")
    p.add_argument("--to", dest="stop", type=int, required=True, metavar="FRAME", help="last frame to reach")
    p.add_argument(
        "--movie",
        metavar="STIMULUS",
        help="the recorded stereo movie: a catalog id (with --catalog), a "
        "manifest, or a movie file (with --layout unless a manifest is beside it)",
    )
    p.add_argument("--catalog", metavar="DIR", help="--movie is an id in this catalog")
    p.add_argument("--layout", choices=LAYOUT_KINDS, help="layout of a --movie file without a manifest")
    p.add_argument("--left-rows", choices=("even", "odd"), default="even", help="row-interleaved: the left eye's rows")
    p.add_argument("--left-frames", metavar="DIR", help="or: folder of the left eye's numbered images")
    p.add_argument("--right-frames", metavar="DIR", help="and the right eye's")
    p.add_argument("--first-frame", type=int, default=0, help="frame number of the first image (default 0)")
    p.add_argument("--fb-max-px", type=float, default=1.0, help="forward-backward limit (default 1 px)")
    p.add_argument("--epipolar-max-px", type=float, default=2.0, help="epipolar limit (default 2 px)")
    p.add_argument("--keep-going", action="store_true", help="continue past untrusted frames (still flagged)")
    _add_cameras(p)
    add_json_option(p)

    p = add_command(
        sub,
        "sample",
        help="sample the features' splines to a CSV or JSON file",
        description="Sample each feature's 3D spline at the given frames and reproject it into both views. "
        f"CSV columns: {', '.join(CSV_COLUMNS)} (metres, pixels, seconds; is_mark = a triangulated "
        "mark, extrapolated = outside the marked range, position held). JSON: per feature its "
        "triangulated marks and the samples (see authoring.tracking.export).",
        examples=[
            "authoring features sample grasp.project.json --sample-frames 0:24 --fps 50 --out traj.json",
            "authoring features sample grasp.project.json --feature r_index_distal_tip --spline pchip --out tip.csv",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument(
        "--out", required=True, metavar="traj.csv|traj.json", help="output file; the suffix picks the format"
    )
    p.add_argument("--feature", action="append", help="only this feature (repeatable; default: all)")
    p.add_argument(
        "--sample-frames",
        metavar="START:STOP[:STEP]",
        help="frames to sample, inclusive, STEP may be fractional (default: each feature's marked range)",
    )
    p.add_argument("--fps", type=float, help="frame rate for t_s (default: the project's source fps)")
    p.add_argument("--spline", choices=SPLINE_KINDS, help="override the features' stored spline kinds")
    p.add_argument("--include-untrusted", action="store_true", help="also use marks flagged by propagation")
    _add_cameras(p)
    add_json_option(p)
    parser.set_defaults(func=run)


def _cameras(args: argparse.Namespace, project: projects.Project) -> tuple[Camera, Camera]:
    out = []
    for eye in EYES:
        path = getattr(args, eye, None)
        cam = read_camera(path)[0] if path else project.camera(eye)
        if cam is None:
            raise ProjectError(
                f"features {args.features_command}: no {eye} camera: calibrate it into the project "
                f"(authoring calibrate ... --project {args.project} --eye {eye}) or pass --{eye} CAMERA.json"
            )
        out.append(cam)
    return out[0], out[1]


def _frames(spec: str | None, first: float, last: float) -> np.ndarray:
    if spec is None:
        return np.arange(math.ceil(first), math.floor(last) + 1, dtype=float)
    parts = spec.split(":")
    try:
        nums = [float(x) for x in parts]
    except ValueError:
        nums = []
    if len(nums) not in (2, 3) or (len(nums) == 3 and nums[2] <= 0) or nums[1] < nums[0]:
        raise ProjectError(
            f"--sample-frames {spec!r}: expected START:STOP or START:STOP:STEP with STOP >= START and STEP > 0"
        )
    step = nums[2] if len(nums) == 3 else 1.0
    count = int(math.floor((nums[1] - nums[0]) / step + 1e-9)) + 1
    return nums[0] + step * np.arange(count)


def _list(project: projects.Project, args: argparse.Namespace) -> None:
    have_cameras = (args.left or "left" in project.cameras) and (args.right or "right" in project.cameras)
    cams = _cameras(args, project) if have_cameras else None
    lines = [] if project.marks.features() else ["no features marked"]
    features = []
    for name in project.marks.features():
        marks = project.marks.of(name)
        untrusted = [m for m in marks if not m.trusted]
        lines.append(f"{name}: {len(marks)} marks ({len(untrusted)} untrusted), spline {project.spline_of(name)}")
        entry: dict[str, Any] = {"feature": name, "marks": len(marks), "untrusted": len(untrusted),
                                 "spline": project.spline_of(name), "points": None, "problem": None}  # fmt: skip
        features.append(entry)
        if cams is None:
            lines.append("  (no cameras: calibrate both eyes to see 3D points)")
            continue
        try:
            pts = feature_points(project.marks, name, *cams)
        except (CalibrationError, TrackingError) as exc:
            lines.append(f"  {exc}")
            entry["problem"] = str(exc)
            continue
        entry["points"] = [
            {"frame": int(f), "xyz": xyz.tolist(), "reprojection_px": err.tolist()}
            for f, xyz, err in zip(pts.frames, pts.xyz, pts.reprojection_px, strict=True)
        ]
        for f, xyz, err in zip(pts.frames, pts.xyz, pts.reprojection_px, strict=True):
            lines.append(
                f"  frame {int(f):6d}  xyz {np.round(xyz, 4).tolist()} m  reprojection {err[0]:.2f} / {err[1]:.2f} px"
            )
        for m in untrusted:
            lines.append(f"  untrusted: frame {m.frame} {m.eye}: {m.note}")
    print_result(args, {"features": features}, lines)


def _frame_source(args: argparse.Namespace) -> GrayFrameSource:
    """The frames to track in: a recorded stereo movie (any layout) or two image folders."""
    folders = args.left_frames is not None or args.right_frames is not None
    if (args.movie is not None) == folders:
        raise ProjectError("features propagate: give --movie STIMULUS, or --left-frames DIR and --right-frames DIR")
    if args.movie is not None:
        if args.first_frame:
            raise ProjectError("features propagate: --first-frame is for image folders; a movie's frames count from 0")
        try:
            return open_movie(args.movie, catalog=args.catalog, layout=args.layout, left_rows=args.left_rows)
        except MovieError as exc:
            raise ProjectError(f"features propagate --movie: {exc}") from exc
    if args.left_frames is None or args.right_frames is None:
        raise ProjectError("features propagate: --left-frames and --right-frames go together (one folder per eye)")
    return ImageFolderSource(args.left_frames, args.right_frames, first_frame=args.first_frame)


def _propagate(project: projects.Project, args: argparse.Namespace) -> projects.Project:
    from authoring.tracking.propagate import PropagationOptions
    from authoring.workbench.actions import propagate

    if not any(project.marks.get(args.feature, args.start, eye) for eye in EYES):
        raise ProjectError(f"features propagate: {args.feature!r} is not marked at frame {args.start}: mark it first")
    both_marked = all(project.marks.get(args.feature, args.start, eye) for eye in EYES)
    have_cameras = (args.left or "left" in project.cameras) and (args.right or "right" in project.cameras)
    cams = _cameras(args, project) if have_cameras else None
    source = _frame_source(args)
    options = PropagationOptions(
        fb_max_px=args.fb_max_px, epipolar_max_px=args.epipolar_max_px, stop_at_untrusted=not args.keep_going
    )
    project, kept = propagate(project, args.feature, args.start, args.stop, source, cameras=cams, options=options)
    frames = sorted({m.frame for m in kept})
    flagged = sorted({m.frame for m in kept if not m.trusted})
    lines = [
        f"propagated {args.feature} to {len(frames)} frame(s)"
        + (f" {frames[0]}..{frames[-1]}" if frames else "")
        + (f"; untrusted: {flagged} ({next(m.note for m in kept if not m.trusted)})" if flagged else "")
    ]
    if not cams and both_marked:
        lines.append("no cameras: the epipolar check was skipped")
    result = {"feature": args.feature, "frames": frames, "untrusted": flagged, "epipolar_check": bool(cams)}
    print_result(args, result, lines)
    return project


def _sample(project: projects.Project, args: argparse.Namespace) -> None:
    left, right = _cameras(args, project)
    names = args.feature or list(project.marks.features())
    if not names:
        raise ProjectError(f"features sample: {args.project} has no marked features")
    fps = args.fps if args.fps is not None else (project.source.fps if project.source else None)
    if fps is not None and not fps > 0:
        raise ProjectError(f"--fps {fps!r}: expected a positive frame rate")
    trajs, pts_all = [], []
    for name in names:
        check_feature_name(name)
        pts = feature_points(project.marks, name, left, right, include_untrusted=args.include_untrusted)
        frames = _frames(args.sample_frames, float(pts.frames[0]), float(pts.frames[-1]))
        kind = args.spline or project.spline_of(name)
        trajs.append(sample_trajectory(pts, frames, left, right, spline=kind))
        pts_all.append(pts)
    fmt = write_trajectories(args.out, trajs, pts_all, fps)
    total = sum(len(t.frames) for t in trajs)
    result = {"out": args.out, "format": fmt, "samples": total, "features": [t.feature for t in trajs]}
    print_result(args, result, f"wrote {total} samples of {len(trajs)} feature(s) to {args.out} ({fmt})")


def run(args: argparse.Namespace) -> int:
    command = args.features_command
    if command == "mark":
        project, new = projects.load_or_new(args.project)
        from authoring.workbench.actions import mark

        project = mark(project, args.feature, args.frame, args.eye, (args.uv[0], args.uv[1]))
        projects.save(project, args.project)
        created = f"created project {args.project}; " if new else ""
        result = {
            "project": args.project,
            "created": new,
            "feature": args.feature,
            "frame": args.frame,
            "eye": args.eye,
        }
        print_result(args, result, f"{created}marked {args.feature} frame {args.frame} {args.eye}")
        return 0
    project = projects.load(args.project)
    if command == "unmark":
        before = len(project.marks)
        project = project.with_marks(project.marks.without(args.feature, args.frame, args.eye))
        removed = before - len(project.marks)
        print_result(args, {"removed": removed}, f"removed {removed} mark(s)")
    elif command == "import":
        from authoring.workbench.exchange import marks_from_json

        items = read_json(args.marks, "marks file", error=ProjectError)
        marks = marks_from_json(items, f"marks file {args.marks!r}")
        project = project.with_marks(project.marks.with_marks(marks))
        print_result(args, {"imported": len(marks)}, f"imported {len(marks)} mark(s)")
    elif command == "spline":
        project = project.with_spline(check_feature_name(args.feature), args.kind)
    elif command == "propagate":
        project = _propagate(project, args)
    elif command == "list":
        _list(project, args)
        return 0
    else:
        _sample(project, args)
        return 0
    projects.save(project, args.project)
    return 0
