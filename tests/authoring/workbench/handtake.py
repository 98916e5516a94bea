"""A tiny take of the hand for the workbench's fit tests (not a test module): a few frames of the
example grasp rasterised through the hand-fit tests' two small cameras over a plate, in a catalog,
and a project with the cameras calibrated, the take as its source and the true pose keyed at frame 0."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from authoring import project as projects
from authoring.export import write_stimulus
from authoring.model.fk import Kinematics
from authoring.model.model import Pose
from authoring.model.rotations import quaternion_from_matrix
from authoring.workbench import actions, posing
from tests.authoring.tracking import handscene

FIRST = 30  # the grasp's frame shown at the take's frame 0
FPS = 50


def truth(frame: int) -> Pose:
    """The hand's true pose at the take's frame `frame`."""
    dofs, roots = handscene.grasp_poses(handscene.hand(), 60)
    root = roots[FIRST + frame]
    return Pose(
        dofs_rad=dofs[FIRST + frame], position_m=root[:3, 3], quaternion_wxyz=quaternion_from_matrix(root[:3, :3])
    )


def tips(pose: Pose) -> NDArray[np.float64]:
    return np.asarray(Kinematics(handscene.hand()).tips(pose.dofs_rad, pose.world_from_model())[0], dtype=np.float64)


def write(folder: Path, frames: int = 3, *, hand_missing_at: int | None = None) -> Path:
    """folder/stimuli with 'take' (`frames` frames; at `hand_missing_at` the plate alone) and 'plate'
    (a still), and folder/fit.project.json; returns the project's path."""
    model, cams, back = handscene.hand(), handscene.cameras(), handscene.plate()
    dofs, roots = handscene.grasp_poses(model, 60)
    take = [back if k == hand_missing_at else handscene.rasterise(model, dofs[FIRST + k], roots[FIRST + k], cams, back)
            for k in range(frames)]  # fmt: skip
    catalog = folder / "stimuli"
    write_stimulus(catalog, "take", [p[0] for p in take], [p[1] for p in take], fps=FPS, catalog=catalog)
    write_stimulus(catalog, "plate", [back[0]], [back[1]], fps=FPS, catalog=catalog)
    path = folder / "fit.project.json"
    source, movie = actions.source_for("take", catalog="stimuli", project_path=path)
    movie.close()
    project = projects.Project(source=source)
    for eye, cam in zip(("left", "right"), cams, strict=True):
        project = project.with_camera(eye, cam.to_json())
    project = posing.set_key(project, model, 0, truth(0))
    projects.save(project, path)
    return path
