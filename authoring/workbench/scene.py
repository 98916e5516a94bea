"""A render scene from a project: its cameras, its keys on its model, over its source movie.

`write_scene(project, project_path, folder)` writes a folder that `authoring render` takes as it is
(the workbench's render preview and catalog export use it, as `authoring project scene` does):

    SCENE.toml        the scene: the source's eye size and fps, the animation's frames, background
                      the source movie (frame k behind frame k) unless `background=False` or the
                      animation is longer than the movie (a slowed-down variant: a plain colour)
    left.cam.json     the project's calibrated cameras (CAMERA.json with their reports)
    right.cam.json
    keys.anim.json    the project's keys (or, with `pose=`, pose.json: one fixed pose)
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import tomli_w

from authoring.animation.io import save_animation
from authoring.errors import ProjectError
from authoring.geometry.files import write_json, write_text_atomic
from authoring.model.library import BUILTIN_MODELS
from authoring.model.model import Model, Pose, pose_to_json
from authoring.project import Project
from authoring.render.scene import SCHEMA_VERSION
from authoring.tracking.marks import EYES
from authoring.workbench.animation_section import section_of
from authoring.workbench.posing import DEFAULT_MODEL

__all__ = ["SCENE_FILE", "write_scene"]

SCENE_FILE = "SCENE.toml"


def _background(project: Project, project_path: str | os.PathLike[str]) -> dict[str, Any]:
    source = project.source
    if source is None or source.movie is None:
        return {}
    catalog = project.catalog_path(project_path)
    if catalog is not None:
        return {"background_stimulus": source.movie, "background_catalog": str(catalog.resolve())}
    path = project.source_path(project_path)
    out: dict[str, Any] = {"background_stimulus": str(Path(path).resolve()) if path is not None else source.movie}
    if source.layout is not None:
        out["background_layout"] = source.layout
    return out


def write_scene(
    project: Project, project_path: str | os.PathLike[str], folder: str | os.PathLike[str], *,
    model: Model | None = None, pose: Pose | None = None, background: bool = True, frames: int | None = None,
) -> Path:  # fmt: skip
    """Write the project's render scene into `folder` (created); returns the SCENE.toml path."""
    out = Path(folder)
    missing = [eye for eye in EYES if eye not in project.cameras]
    if missing:
        raise ProjectError(f"a render scene needs both cameras: calibrate the {' and '.join(missing)} camera first")
    source = project.source
    if source is None or source.image_size is None or source.fps is None:
        raise ProjectError("a render scene needs the source movie's size and fps: set it (authoring project source)")
    section = section_of(project)
    if pose is None and section.animation is None:
        raise ProjectError("a render scene needs keys: set at least one (authoring keyframes key)")
    out.mkdir(parents=True, exist_ok=True)
    for eye in EYES:
        write_json(out / f"{eye}.cam.json", dict(project.cameras[eye]), "camera file")
    spec = section.model or DEFAULT_MODEL
    if spec not in BUILTIN_MODELS and not Path(spec).is_absolute():
        spec = str((Path(project_path).parent / spec).resolve())
    actor: dict[str, Any] = {"name": "model", "model": spec}
    length = frames
    if pose is not None:
        if model is None:
            raise ProjectError("write_scene: a fixed pose needs its model")
        write_json(out / "pose.json", pose_to_json(model, pose), "pose")
        actor["pose"] = "pose.json"
        length = length or 1
    else:
        assert section.animation is not None
        save_animation(section.animation, out / "keys.anim.json")
        actor["animation"] = "keys.anim.json"
        length = length or section.animation.frame_count
    output: dict[str, Any] = {
        "eye_size": list(source.image_size),
        "fps": source.fps,
        "frames": length,
        "codec": "mjpeg",
    }
    fits = source.frame_count is None or length <= source.frame_count
    if background and fits:
        output.update(_background(project, project_path))
    scene = {
        "schema_version": SCHEMA_VERSION, "output": output, "cameras": {"left": "left.cam.json", "right": "right.cam.json"},
        "actor": [actor],
    }  # fmt: skip
    path = out / SCENE_FILE
    write_text_atomic(path, "# Written from an authoring project (authoring project scene); see `authoring render --help`.\n"
                      + tomli_w.dumps(scene))  # fmt: skip
    return path
