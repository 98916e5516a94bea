"""`authoring project ACTION PROJECT.json`: the project file's source movie, calibration matches, scene.

    source   the recorded stereo movie the project works on (a file in any layout, a manifest, or
             an id in a --catalog); its frame rate, frame count and eye size are read from it
    show     what the project holds: source, matches and cameras per eye, features, keys
    match    one 2D-3D calibration match of an eye: a known 3D point (--xyz, or --point NAME of
             --object OBJECT.json) and its clicked pixel --uv; compute with
             `authoring calibrate --project PROJECT.json --eye EYE` (no POINTS.json)
    unmatch  remove an eye's match by its number (0-based, as `show` lists them)
    scene    write a render scene of the project (cameras, keys, the movie behind) into a folder,
             for `authoring render DIR/SCENE.toml --preview OUT.png` or `--catalog DIR --id ID`
    import   bring a file another command made into the project: a camera, matches, marks,
             tracks, an animation (ANIM.json of animate, warp or retarget) or a render scene
    export   write the project's part as that command writes it, for the commands to go on with

With import and export the command line and the workbench work on one project: an animator can
switch at any step (see `authoring project import --help` for the kinds and their files).

These are the workbench's actions (`authoring workbench PROJECT`) as commands; the workbench saves
the same project file. Pixels: origin top-left, v down; 3D: metres. OBJECT.json:
{"points": [{"name": "A1", "xyz": [x, y, z]}, ...]}. A project is created where it does not exist.
"""

from __future__ import annotations

import argparse
from typing import Any

from authoring import project as projects
from authoring.errors import ProjectError
from authoring.tracking.marks import EYES
from authoring.workbench import actions, exchange
from authoring.workbench.animation_section import key_times, section_of
from authoring.workbench.exchange import project_relative
from authoring.workbench.scene import write_scene
from authoring.workbench.target import read_object
from protocol.stimulus import LAYOUT_KINDS
from protocol.util.command_line import add_actions, add_command, add_json_option, print_result

__all__ = ["register"]


def _source(args: argparse.Namespace) -> int:
    project, _ = projects.load_or_new(args.project)
    catalog = None if args.catalog is None else project_relative(args.catalog, args.project)
    spec = args.movie if args.catalog is not None else project_relative(args.movie, args.project)
    source, movie = actions.source_for(spec, catalog=catalog, layout=args.layout, project_path=args.project)
    movie.close()
    projects.save(project.with_source(source), args.project)
    print_result(
        args,
        {
            "project": args.project,
            "movie": source.movie,
            "catalog": source.catalog,
            "layout": source.layout,
            "fps": source.fps,
            "frame_count": source.frame_count,
            "image_size": list(source.image_size or ()),
        },
    )
    return 0


def summary(project: projects.Project) -> dict[str, Any]:
    """What `project show --json` prints."""
    src = project.source
    section = section_of(project)
    eyes = {}
    for eye in EYES:
        corr = project.correspondences.get(eye)
        record = project.cameras.get(eye)
        eyes[eye] = {
            "matches": [] if corr is None else [{"xyz": x.tolist(), "uv": u.tolist()} for x, u in zip(corr.xyz, corr.uv, strict=True)],
            "calibrated": record is not None, "rms_px": None if record is None else record.get("rms_px"),
        }  # fmt: skip
    return {
        "source": None if src is None else {"movie": src.movie, "catalog": src.catalog, "layout": src.layout, "fps": src.fps,
                                            "frame_count": src.frame_count},
        "eyes": eyes,
        "features": {name: len(project.marks.of(name)) for name in project.marks.features()},
        "model": section.model, "snaps": dict(section.snaps), "keys": key_times(section.animation),
    }  # fmt: skip


def _show(args: argparse.Namespace) -> int:
    info = summary(projects.load(args.project))
    if args.json:
        print_result(args, info)
        return 0
    src = info["source"]
    print(f"source: {'none' if src is None else src['movie']}"
          + ("" if src is None else f" ({src['frame_count']} frames at {src['fps']:g} fps)"))  # fmt: skip
    for eye, e in info["eyes"].items():
        rms = f", calibrated: rms {e['rms_px']:.3f} px" if e["calibrated"] else ""
        print(f"{eye}: {len(e['matches'])} matches{rms}")
        for i, m in enumerate(e["matches"]):
            print(f"  {i:3d}  xyz {m['xyz']} m  uv {m['uv']} px")
    for name, count in info["features"].items():
        print(f"feature {name}: {count} marks")
    keyed = sorted({t for times in info["keys"].values() for t in times})
    print(f"model: {info['model'] or 'hand-right (default)'}; keys at {keyed} s; snaps {info['snaps']}")
    return 0


def _match(args: argparse.Namespace) -> int:
    project, _ = projects.load_or_new(args.project)
    if (args.xyz is None) == (args.point is None):
        raise ProjectError("project match: give --xyz X Y Z, or --point NAME with --object OBJECT.json")
    if args.point is not None:
        if args.object is None:
            raise ProjectError(
                f"project match --point {args.point!r}: needs --object OBJECT.json (the calibration object)"
            )
        xyz = read_object(args.object).point(args.point)
    else:
        xyz = args.xyz
    project = actions.add_match(project, args.eye, xyz, args.uv)
    projects.save(project, args.project)
    count = len(project.correspondences[args.eye].xyz)
    print_result(args, {"eye": args.eye, "matches": count}, f"{args.eye}: {count} matches")
    return 0


def _unmatch(args: argparse.Namespace) -> int:
    project = actions.remove_match(projects.load(args.project), args.eye, args.index)
    projects.save(project, args.project)
    count = len(project.correspondences[args.eye].xyz)
    print_result(args, {"eye": args.eye, "matches": count}, f"{args.eye}: {count} matches")
    return 0


def _scene(args: argparse.Namespace) -> int:
    path = write_scene(projects.load(args.project), args.project, args.out, background=not args.no_background)
    print_result(args, {"scene": str(path)})
    return 0


def _import(args: argparse.Namespace) -> int:
    project, new = projects.load_or_new(args.project)
    project = exchange.import_file(project, args.project, args.kind, args.file, eye=args.eye, model=args.model,
                                   actor=args.actor)  # fmt: skip
    projects.save(project, args.project)
    info = summary(project)
    keyed = sorted({t for times in info["keys"].values() for t in times})
    result = {"project": args.project, "created": new, "kind": args.kind, "file": args.file, "keys_s": keyed,
              "marks": sum(info["features"].values()), "calibrated": [e for e in EYES if info["eyes"][e]["calibrated"]]}  # fmt: skip
    print_result(args, result, f"imported {args.kind} {args.file} into {args.project}"
                 + (" (created)" if new else "") + f"; keys at {keyed} s, {result['marks']} marks")  # fmt: skip
    return 0


def _export(args: argparse.Namespace) -> int:
    project = projects.load(args.project)
    written = exchange.export_file(project, args.project, args.kind, args.out, eye=args.eye)
    print_result(args, {"kind": args.kind, "out": str(written)}, f"exported {args.kind} to {written}")
    return 0


_KINDS_HELP = """\
KIND and its file:
  camera     CAMERA.json of one eye (--eye), as calibrate --out and calibrate-import write
  matches    POINTS.json of one eye (--eye): the clicked 2D-3D matches calibrate reads
  marks      MARKS.json, as features import reads
  tracks     3D trajectories: features sample's .json or .csv, or animate solve's FEATURES.json;
             imported as marks projected through the project's cameras at every whole frame
  animation  ANIM.json of animate solve / key, warp time / motion, animate retarget: the keys and
             their model (--model for a model file's animation)
  scene      SCENE.toml: its cameras, an actor's animation and model (--actor), its background
             stimulus as the source movie; exported: a scene folder, as project scene writes"""


def _exchange_parser(sub: Any, name: str, help_text: str, examples: list[str]) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = add_command(sub, name, help=help_text, description=f"{help_text}.\n\n{_KINDS_HELP}",
                                             examples=examples)  # fmt: skip
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("kind", metavar="KIND", choices=exchange.KINDS, help=", ".join(exchange.KINDS))
    p.add_argument("--eye", choices=EYES, help="the eye of a camera or of matches")
    add_json_option(p)
    return p


def register(subparsers: Any) -> None:
    parser = add_command(
        subparsers,
        "project",
        help="a project's source movie, calibration matches and render scene",
        description=__doc__,
        examples=[
            "authoring project source grasp.project.json take1 --catalog stimuli",
            "authoring project show grasp.project.json",
        ],
    )
    sub = add_actions(parser, dest="project_command")
    p = add_command(
        sub,
        "source",
        help="set the recorded stereo movie (creates the project if missing)",
        examples=[
            "authoring project source grasp.project.json take1 --catalog stimuli",
            "authoring project source grasp.project.json pal.mkv --layout row-interleaved",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("movie", metavar="MOVIE", help="a movie or manifest file, or a stimulus id with --catalog")
    p.add_argument("--catalog", metavar="DIR", help="MOVIE is an id in this catalog")
    p.add_argument(
        "--layout", choices=LAYOUT_KINDS, help="layout of a movie file without a manifest (default: told from the file)"
    )
    add_json_option(p)
    p.set_defaults(action=_source)
    p = add_command(
        sub,
        "show",
        help="source, matches, cameras, features and keys",
        examples=["authoring project show grasp.project.json", "authoring project show grasp.project.json --json"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    add_json_option(p)
    p.set_defaults(action=_show)
    p = add_command(
        sub,
        "match",
        help="add a 2D-3D calibration match of one eye",
        examples=[
            "authoring project match grasp.project.json --eye left --object OBJECT.json --point A1 --uv 212 140",
            "authoring project match grasp.project.json --eye right --xyz 0.1 0 0.05 --uv 330.5 96",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--eye", choices=EYES, required=True)
    p.add_argument("--uv", type=float, nargs=2, required=True, metavar=("U", "V"), help="the clicked pixel")
    p.add_argument("--xyz", type=float, nargs=3, metavar=("X", "Y", "Z"), help="the known 3D point (metres)")
    p.add_argument("--point", metavar="NAME", help="or: the point of this name in --object")
    p.add_argument("--object", metavar="OBJECT.json", help="the calibration object's points")
    add_json_option(p)
    p.set_defaults(action=_match)
    p = add_command(
        sub,
        "unmatch",
        help="remove one match of an eye",
        examples=["authoring project unmatch grasp.project.json --eye left --index 3"],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--eye", choices=EYES, required=True)
    p.add_argument("--index", type=int, required=True, help="the match's number (0-based, see show)")
    add_json_option(p)
    p.set_defaults(action=_unmatch)
    p = add_command(
        sub,
        "scene",
        help="write a render scene of the project into a folder",
        examples=[
            "authoring project scene grasp.project.json --out scene",
            "authoring project scene grasp.project.json --out scene --no-background",
        ],
    )
    p.add_argument("project", metavar="PROJECT.json")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--no-background", action="store_true", help="a plain background instead of the source movie")
    add_json_option(p)
    p.set_defaults(action=_scene)
    p = _exchange_parser(sub, "import", "bring a file a command made into the project (created if missing)", [
        "authoring project import grasp.project.json animation grasp.anim.json",
        "authoring project import grasp.project.json camera left.cam.json --eye left",
        "authoring project import grasp.project.json scene check.scene.toml --actor hand",
    ])  # fmt: skip
    p.add_argument("file", metavar="FILE")
    p.add_argument("--model", metavar="MODEL", help="the model an animation poses (default: the one it names)")
    p.add_argument("--actor", metavar="NAME", help="a scene's actor whose animation to take (default: the first)")
    p.set_defaults(action=_import)
    p = _exchange_parser(sub, "export", "write the project's part as the command that makes it does", [
        "authoring project export grasp.project.json animation edited.anim.json",
        "authoring project export grasp.project.json marks marks.json",
        "authoring project export grasp.project.json scene scene-dir",
    ])  # fmt: skip
    p.add_argument("out", metavar="OUT", help="the file to write (for a scene: a folder)")
    p.set_defaults(action=_export)
