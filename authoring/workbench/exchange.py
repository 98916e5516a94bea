"""One project for the command line and the window: what the commands write, into a project and out.

`import_file(project, project_path, kind, path)` brings a file a command made into the project;
`export_file(project, project_path, kind, path)` writes the project's part as that command writes it,
so an animator can switch between the commands and the workbench at any step (`authoring project
import` / `export`):

    camera     CAMERA.json of one eye (`calibrate --out`, `calibrate-import --out`)
    matches    POINTS.json of one eye, the clicked 2D-3D matches (`calibrate`'s input)
    marks      MARKS.json, {"marks": [{"feature", "frame", "eye", "uv", "source", "trusted", "note"}]}
               (`features import`'s input; source, trusted and note optional)
    tracks     3D feature trajectories: `features sample`'s JSON or CSV, or FEATURES.json of
               `animate solve` ({"fps", "features": {name: [[x, y, z] or null per frame]}}); imported
               as marks in both eyes at every whole frame, the 3D point projected through the
               project's cameras (a note says where it came from), so they triangulate back to it
    animation  ANIM.json (`animate solve`, `animate key`, `warp time`, `warp motion`, `animate
               retarget`): the project's keys and the model they pose (its own, or the one given)
    scene      SCENE.toml (`authoring render`): its two cameras, one actor's animation and model,
               and its background stimulus as the source movie; exported, the folder
               `authoring project scene` writes

An import replaces what the project holds of that kind (a camera, an eye's matches, the keys) or
adds to it (marks and tracks replace only the marks at the same frame and eye).
"""

from __future__ import annotations

import csv
import os
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal, cast

import numpy as np

from authoring.animation.io import load_animation, save_animation
from authoring.animation.tracks import Animation
from authoring.errors import AuthoringError, CalibrationError, ProjectError
from authoring.geometry.files import camera_from_json, read_points
from authoring.model.library import BUILTIN_MODELS
from authoring.project import Correspondences, Project
from authoring.render.scene import load_scene
from authoring.tracking.export import write_trajectories
from authoring.tracking.features import feature_points, sample_trajectory
from authoring.tracking.marks import EYES, Eye, Mark
from authoring.workbench import actions
from authoring.workbench.animation_section import section_of, with_section
from authoring.workbench.posing import DEFAULT_MODEL, with_model
from authoring.workbench.scene import write_scene
from protocol.util.json_files import read_json, write_json

__all__ = [
    "EYE_KINDS",
    "KINDS",
    "Kind",
    "export_file",
    "import_file",
    "marks_from_json",
    "marks_to_json",
    "project_relative",
]

Kind = Literal["camera", "matches", "marks", "tracks", "animation", "scene"]
KINDS: tuple[Kind, ...] = ("camera", "matches", "marks", "tracks", "animation", "scene")
EYE_KINDS = frozenset({"camera", "matches"})  # the kinds of one eye
_MARK_KEYS = {"feature", "frame", "eye", "uv", "source", "trusted", "note"}
_MAX_TRACK_FRAMES = 1_000_000


def project_relative(path: str | os.PathLike[str], project_path: str | os.PathLike[str]) -> str:
    """A path given on the command line or read from a file (relative to the working folder) as the
    project stores it: relative to the project file's folder, or absolute where it is."""
    if Path(path).is_absolute():
        return str(path)
    return os.path.relpath(Path(path).resolve(), Path(project_path).resolve().parent)


# ---- marks -----------------------------------------------------------------------------------------
def marks_from_json(obj: Any, where: str) -> list[Mark]:
    """The marks of MARKS.json; ProjectError naming the file, the mark and the key."""
    items: Any = obj.get("marks") if isinstance(obj, dict) and set(obj) == {"marks"} else None
    if not isinstance(items, list):
        raise ProjectError(f'{where}: expected {{"marks": [{{"feature", "frame", "eye", "uv": [u, v]}}, ...]}}')
    marks = []
    for i, m in enumerate(items):
        here = f"{where} mark {i}"
        if not isinstance(m, dict) or set(m) - _MARK_KEYS or not {"feature", "frame", "eye", "uv"} <= set(m):
            raise ProjectError(
                f"{here}: expected the keys feature, frame, eye, uv (and source, trusted, note), got {m!r}"
            )
        uv: Any = m["uv"]
        if not isinstance(uv, list) or len(uv) != 2:
            raise ProjectError(f"{here}: uv = {uv!r}: expected [u, v]")
        try:
            marks.append(Mark(feature=m["feature"], frame=m["frame"], eye=m["eye"], uv=(uv[0], uv[1]),
                              source=m.get("source", "manual"), trusted=m.get("trusted", True) is True,
                              note=str(m.get("note", ""))))  # fmt: skip
        except AuthoringError as exc:
            raise ProjectError(f"{here}: {exc}") from exc
    return marks


def marks_to_json(project: Project) -> dict[str, Any]:
    """MARKS.json of every mark of the project (what `marks_from_json` reads back)."""
    return {"marks": [{"feature": m.feature, "frame": m.frame, "eye": m.eye, "uv": list(m.uv), "source": m.source,
                       "trusted": m.trusted, "note": m.note} for m in project.marks.marks]}  # fmt: skip


# ---- tracks ----------------------------------------------------------------------------------------
def _track_rows(path: Path, where: str) -> dict[str, dict[int, list[float]]]:
    """feature -> frame -> xyz of a trajectory file, whole frames only, extrapolated samples left out."""
    out: dict[str, dict[int, list[float]]] = {}

    def put(name: Any, frame: Any, xyz: Any) -> None:
        if xyz is None or not float(frame).is_integer():
            return
        point = [float(c) for c in xyz]
        if not isinstance(name, str) or len(point) != 3 or not 0 <= float(frame) < _MAX_TRACK_FRAMES:
            raise ProjectError(f"{where}: feature {name!r} frame {frame!r}: expected a name, a frame >= 0, [x, y, z]")
        out.setdefault(name, {})[int(frame)] = point

    try:
        if path.suffix.lower() == ".csv":
            with open(path, encoding="utf-8", newline="") as handle:
                for row in csv.DictReader(handle):
                    if row.get("extrapolated", "0") not in ("1", "true", "True"):
                        put(row["feature"], float(row["frame"]), [row["x_m"], row["y_m"], row["z_m"]])
            return out
        obj = read_json(path, "tracks file", error=ProjectError)
        features = obj.get("features") if isinstance(obj, dict) else None
        if not isinstance(features, dict):
            raise ProjectError(f'{where}: expected {{"features": {{...}}}} (features sample JSON, or FEATURES.json)')
        for name, track in features.items():
            if isinstance(track, list):  # FEATURES.json: a point (or null) per frame
                for frame, xyz in enumerate(track):
                    put(name, frame, xyz)
                continue
            s = track["samples"]
            for frame, xyz, extrapolated in zip(s["frames"], s["xyz_m"], s["extrapolated"], strict=True):
                if not extrapolated:
                    put(name, frame, xyz)
    except OSError as exc:
        raise ProjectError(f"{where}: cannot be read ({exc.strerror or exc})") from exc
    except (KeyError, TypeError, ValueError) as exc:
        raise ProjectError(f"{where}: not a trajectory file of features sample or animate solve ({exc!r})") from exc
    return out


def _import_tracks(project: Project, path: Path) -> Project:
    where = f"tracks file {str(path)!r}"
    cams = actions.cameras_of(project)
    if cams is None:
        raise ProjectError(f"importing {where}: the 3D points become marks through both cameras: calibrate them first")
    marks = []
    for name, frames in _track_rows(path, where).items():
        xyz = np.array(list(frames.values()), dtype=np.float64).reshape(-1, 3)
        for eye, camera in zip(EYES, cams, strict=True):
            for frame, uv in zip(frames, camera.project(xyz), strict=True):
                marks.append(Mark(feature=name, frame=frame, eye=eye, uv=(float(uv[0]), float(uv[1])),
                                  note=f"projected from {path.name}"))  # fmt: skip
    return project.with_marks(project.marks.with_marks(marks))


def _export_tracks(project: Project, path: Path) -> None:
    cams = actions.cameras_of(project)
    if cams is None:
        raise ProjectError("exporting tracks: calibrate both cameras first (the tracks are the marks triangulated)")
    if not project.marks.features():
        raise ProjectError("exporting tracks: the project has no marked features")
    trajectories, points = [], []
    for name in project.marks.features():
        pts = feature_points(project.marks, name, *cams)
        frames = np.arange(int(pts.frames[0]), int(pts.frames[-1]) + 1, dtype=np.float64)
        trajectories.append(sample_trajectory(pts, frames, *cams, spline=project.spline_of(name)))
        points.append(pts)
    write_trajectories(path, trajectories, points, None if project.source is None else project.source.fps)


# ---- animation -------------------------------------------------------------------------------------
def _with_animation(project: Project, project_path: str | os.PathLike[str], anim: Animation, model: str,
                    where: str) -> Project:  # fmt: skip
    source = project.source
    if source is not None and source.fps is not None and abs(anim.fps - source.fps) > 1e-6:
        raise ProjectError(
            f"{where}: {anim.fps:g} fps, the project's source movie {source.fps:g} fps: keys are set at the "
            "source's frames (make the animation at the source's rate: animate new --fps, animate solve's FEATURES.json)"
        )
    project = with_model(project, model, project_path)
    return with_section(project, replace(section_of(project), animation=anim))


def _import_animation(project: Project, project_path: str | os.PathLike[str], path: Path, model: str | None) -> Project:
    anim = load_animation(path)
    if model is None and anim.model not in BUILTIN_MODELS:
        raise ProjectError(
            f"animation {str(path)!r} is of model {anim.model!r}, not a built-in one: name its model file (--model)"
        )
    return _with_animation(project, project_path, anim, model or anim.model, f"animation {str(path)!r}")


def _export_animation(project: Project, path: Path) -> None:
    section = section_of(project)
    if section.animation is None:
        raise ProjectError("exporting the animation: the project has no keys yet (authoring keyframes key)")
    save_animation(replace(section.animation, model=Path(section.model or DEFAULT_MODEL).name.split(".")[0]), path)


# ---- scene -----------------------------------------------------------------------------------------
def _import_scene(project: Project, project_path: str | os.PathLike[str], path: Path, actor: str | None) -> Project:
    scene = load_scene(path)
    where = f"scene {str(path)!r}"
    if scene.cameras is None:
        raise ProjectError(f"{where}: its cameras are a display geometry: a project needs two calibrated cameras")
    for eye, camera in zip(EYES, (scene.cameras.left, scene.cameras.right), strict=True):
        project = _import_camera(project, eye, camera)
    animated = [a for a in scene.actors if a.animation is not None and (actor is None or a.name == actor)]
    if not animated:
        names = ", ".join(a.name for a in scene.actors if a.animation is not None) or "none"
        raise ProjectError(f"{where}: no animated actor {actor or ''}".rstrip() + f" (animated actors: {names})")
    chosen = animated[0]
    assert chosen.animation is not None
    out = scene.output
    if out.background_stimulus is not None:
        catalog = None if out.background_catalog is None else project_relative(out.background_catalog, project_path)
        spec = (
            out.background_stimulus if catalog is not None else project_relative(out.background_stimulus, project_path)
        )
        source, movie = actions.source_for(spec, catalog=catalog, layout=out.background_layout,
                                           project_path=project_path)  # fmt: skip
        movie.close()
        project = project.with_source(source)
    model = chosen.model if chosen.model in BUILTIN_MODELS else project_relative(chosen.model, project_path)
    return _with_animation(project, project_path, load_animation(chosen.animation), model, where)


# ---- cameras and matches ---------------------------------------------------------------------------
def _import_camera(project: Project, eye: Eye, path: Path) -> Project:
    where = f"camera file {str(path)!r}"
    obj = read_json(path, "camera file", error=CalibrationError)
    size = camera_from_json(obj, where).image_size
    source = project.source
    if source is not None and source.image_size is not None and tuple(size) != tuple(source.image_size):
        raise ProjectError(
            f"{where}: a {size[0]}x{size[1]} camera, the project's source movie has {source.image_size[0]}x"
            f"{source.image_size[1]} eyes: expected a camera of the source's eye size"
        )
    return project.with_camera(eye, obj)


def import_file(
    project: Project, project_path: str | os.PathLike[str], kind: Kind, path: str | os.PathLike[str], *,
    eye: Eye | None = None, model: str | None = None, actor: str | None = None,
) -> Project:  # fmt: skip
    """The project with the file `path` of `kind` in it (see the module docstring); `eye` for the
    kinds of one eye, `model` for an animation of a model file, `actor` to choose a scene's actor."""
    file = Path(path)
    if kind in EYE_KINDS and eye is None:
        raise ProjectError(f"importing {kind} {str(path)!r}: which eye is it? (--eye left or right)")
    if kind == "camera":
        return _import_camera(project, cast(Eye, eye), file)
    if kind == "matches":
        size, xyz, uv = read_points(file)
        return project.with_correspondences(cast(Eye, eye), Correspondences(image_size=size, xyz=xyz, uv=uv))
    if kind == "marks":
        marks = marks_from_json(read_json(file, "marks file", error=ProjectError), f"marks file {str(path)!r}")
        return project.with_marks(project.marks.with_marks(marks))
    if kind == "tracks":
        return _import_tracks(project, file)
    if kind == "animation":
        return _import_animation(project, project_path, file, model)
    return _import_scene(project, project_path, file, actor)


def export_file(
    project: Project, project_path: str | os.PathLike[str], kind: Kind, path: str | os.PathLike[str], *,
    eye: Eye | None = None,
) -> Path:  # fmt: skip
    """Write the project's part of `kind` to `path` as its command writes it; returns what was written
    (for a scene, its SCENE.toml in the folder `path`)."""
    file = Path(path)
    if kind in EYE_KINDS and eye is None:
        raise ProjectError(f"exporting {kind}: of which eye? (--eye left or right)")
    if kind == "camera":
        if eye not in project.cameras:
            raise ProjectError(f"exporting the {eye} camera: it is not calibrated yet (authoring calibrate --project)")
        write_json(file, dict(project.cameras[cast(Eye, eye)]), "camera file", error=CalibrationError)
    elif kind == "matches":
        corr = project.correspondences.get(cast(Eye, eye))
        if corr is None:
            raise ProjectError(f"exporting the {eye} matches: there are none (authoring project match)")
        points = [{"xyz": x.tolist(), "uv": u.tolist()} for x, u in zip(corr.xyz, corr.uv, strict=True)]
        write_json(file, {"image_size": list(corr.image_size), "points": points}, "points file", error=ProjectError)
    elif kind == "marks":
        write_json(file, marks_to_json(project), "marks file", error=ProjectError)
    elif kind == "tracks":
        _export_tracks(project, file)
    elif kind == "animation":
        _export_animation(project, file)
    else:
        return write_scene(project, project_path, file)
    return file
