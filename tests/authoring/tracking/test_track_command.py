"""`authoring track`: bad input ends it with exit status 1 and one line naming the frame."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

from authoring import project as projects
from authoring.cli import main
from authoring.export import write_stimulus
from authoring.model.model import Pose, pose_to_json
from authoring.model.rotations import quaternion_from_matrix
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
