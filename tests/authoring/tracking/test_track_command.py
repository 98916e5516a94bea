"""`authoring track`: bad input ends it with exit status 1 and one line naming the frame."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np

from authoring import project as projects
from authoring.animation.io import load_animation
from authoring.cli import main
from authoring.export import write_stimulus
from authoring.model.fk import Kinematics
from authoring.model.model import Model, Pose, pose_to_json
from authoring.model.rotations import quaternion_from_matrix, rigid_transform
from protocol.util.json_files import dumps
from tests.authoring.tracking import handscene


def test_a_plate_of_another_size_ends_the_command_with_one_line(tmp_path: Path) -> None:
    model = handscene.hand()
    cams = handscene.cameras()
    dofs, roots = handscene.grasp_poses(model, 60)
    back = handscene.plate()
    take = [handscene.rasterise(model, dofs[k], roots[k], cams, back) for k in (30, 31)]
    catalog = tmp_path / "stimuli"
    write_stimulus(catalog, "take", [p[0] for p in take], [p[1] for p in take], fps=50, catalog=catalog)
    small = [(b[:-8, :-16].copy(),) for b in back]
    write_stimulus(catalog, "plate", [small[0][0]], [small[1][0]], fps=50, catalog=catalog)
    project = projects.Project(cameras={eye: cam.to_json() for eye, cam in zip(("left", "right"), cams, strict=True)})
    projects.save(project, tmp_path / "p.json")
    pose = Pose(
        dofs_rad=dofs[30], position_m=roots[30][:3, 3], quaternion_wxyz=quaternion_from_matrix(roots[30][:3, :3])
    )
    (tmp_path / "first.pose.json").write_text(dumps(pose_to_json(model, pose)), encoding="utf-8")
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        status = main(["track", str(tmp_path / "p.json"), "--movie", "take", "--plate", "plate", "--catalog", str(catalog),
                       "--start-pose", str(tmp_path / "first.pose.json"), "--out", str(tmp_path / "fit.anim.json")])  # fmt: skip
    lines = [line for line in err.getvalue().splitlines() if not line.startswith("track:")]  # the progress line, if any
    assert status == 1
    assert len(lines) == 1 and lines[0].startswith("authoring track: frame 0 left eye: the plate is 368x136"), lines
    assert not (tmp_path / "fit.anim.json").exists()


def test_a_short_take_is_tracked_into_keys_and_one_json_object(tmp_path: Path) -> None:
    model = handscene.hand()
    cams = handscene.cameras()
    dofs, roots = handscene.grasp_poses(model, 60)
    back = handscene.plate()
    take = [handscene.rasterise(model, dofs[k], roots[k], cams, back) for k in (30, 31, 32)]
    catalog = tmp_path / "stimuli"
    write_stimulus(catalog, "take", [p[0] for p in take], [p[1] for p in take], fps=50, catalog=catalog)
    write_stimulus(catalog, "plate", [back[0]], [back[1]], fps=50, catalog=catalog)
    project = projects.Project(cameras={eye: cam.to_json() for eye, cam in zip(("left", "right"), cams, strict=True)})
    projects.save(project, tmp_path / "p.json")
    pose = Pose(
        dofs_rad=dofs[30], position_m=roots[30][:3, 3], quaternion_wxyz=quaternion_from_matrix(roots[30][:3, :3])
    )
    (tmp_path / "first.pose.json").write_text(dumps(pose_to_json(model, pose)), encoding="utf-8")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = main(["track", str(tmp_path / "p.json"), "--movie", "take", "--plate", "plate", "--catalog", str(catalog),
                       "--start-pose", str(tmp_path / "first.pose.json"), "--out", str(tmp_path / "fit.anim.json"), "--json"])  # fmt: skip
    assert status == 0
    result = json.loads(out.getvalue())
    assert result["frames"] == [0, 2] and len(result["residual_px"]) == 3
    animation = load_animation(tmp_path / "fit.anim.json")
    assert animation.frame_count == 3 and set(animation.dofs) == set(model.dofs.names)
    fitted = animation.frames(model)
    truth = surface_tips(model, dofs[32], roots[32])
    tips = surface_tips(model, fitted.dofs_rad[2], rigid_transform(fitted.positions_m[2], fitted.quaternions_wxyz[2]))
    assert np.linalg.norm(tips - truth, axis=1).max() < 0.008  # stated tolerance, as for the library's track


def surface_tips(model: Model, dofs: np.ndarray, root: np.ndarray) -> np.ndarray:
    return Kinematics(model).tips(dofs, root)[0]
