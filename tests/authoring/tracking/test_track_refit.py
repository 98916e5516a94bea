"""`authoring track --refit`: spans of an earlier fit re-fitted from the animator's corrected marks.

On a 4-frame take of the hand rasterised at known poses (the hand-fit tests' scene): a fit whose
frames 2..3 are wrong (root 6 mm off, a finger bent) is re-fitted there from marks of the true tips;
those frames come to the truth, every key outside the span stays as it was, and the file is
written whole. Bad input (a frame outside the take, spans that overlap, no fit to start from, a
pose option that has no use here) is one line, with nothing written.
"""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.io import load_animation, save_animation
from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.cli import main
from authoring.export import write_stimulus
from authoring.model.fk import Kinematics
from authoring.model.model import Model
from authoring.model.rotations import quaternion_from_matrix, rigid_transform
from authoring.tracking.marks import Mark, MarkSet
from tests.authoring.tracking import handscene

FIRST, FRAMES, FPS = 30, 4, 50  # the grasp's frames 30..33
WRONG = (2, 3)  # the frames the earlier fit got wrong
OFFSET_M = np.array([0.006, 0.0, 0.0])
BENT_DOF, BENT_RAD = "r_index_flexion1", 0.25


def _tips(model: Model, dofs: np.ndarray, root: np.ndarray) -> np.ndarray:
    return np.asarray(Kinematics(model).tips(dofs, root)[0])


@pytest.fixture(scope="module")
def take(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """stimuli/ (take, plate), p.json (the cameras, and marks of the true tips at the wrong frames)
    and old.anim.json (the true poses keyed at every frame, wrong at WRONG)."""
    folder = tmp_path_factory.mktemp("refit")
    model, cams, back = handscene.hand(), handscene.cameras(), handscene.plate()
    dofs, roots = handscene.grasp_poses(model, 60)
    take = [handscene.rasterise(model, dofs[FIRST + k], roots[FIRST + k], cams, back) for k in range(FRAMES)]
    catalog = folder / "stimuli"
    write_stimulus(catalog, "take", [p[0] for p in take], [p[1] for p in take], fps=FPS, catalog=catalog)
    write_stimulus(catalog, "plate", [back[0]], [back[1]], fps=FPS, catalog=catalog)
    marks = []
    for frame in WRONG:
        tips = _tips(model, dofs[FIRST + frame], roots[FIRST + frame])
        for eye, cam in zip(("left", "right"), cams, strict=True):
            uv = cam.project(tips)
            marks += [Mark(feature=tip, frame=frame, eye=eye, uv=(float(uv[t, 0]), float(uv[t, 1])))
                      for t, tip in enumerate(model.tips)]  # fmt: skip
    project = projects.Project(cameras={eye: cam.to_json() for eye, cam in zip(("left", "right"), cams, strict=True)},
                               marks=MarkSet(marks=tuple(marks)))  # fmt: skip
    projects.save(project, folder / "p.json")
    values = dofs[FIRST : FIRST + FRAMES].copy()
    positions = roots[FIRST : FIRST + FRAMES, :3, 3].copy()
    for frame in WRONG:
        values[frame, model.dofs.names.index(BENT_DOF)] += BENT_RAD
        positions[frame] += OFFSET_M
    times = np.arange(FRAMES) / FPS
    quats = np.array([quaternion_from_matrix(r[:3, :3]) for r in roots[FIRST : FIRST + FRAMES]])
    old = Animation(model=model.name, fps=FPS, frame_count=FRAMES,
                    dofs={n: Track(times_s=times, values_rad=values[:, j]) for j, n in enumerate(model.dofs.names)},
                    root=RootTrack(times_s=times, positions_m=positions, quaternions_wxyz=quats))  # fmt: skip
    save_animation(old, folder / "old.anim.json")
    return folder


def _track(folder: Path, *argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = main(["track", str(folder / "p.json"), "--movie", "take", "--plate", "plate",
                       "--catalog", str(folder / "stimuli"), *argv])  # fmt: skip
    return status, out.getvalue(), err.getvalue()


def _worst_tip_error_m(model: Model, animation: Animation, frame: int) -> float:
    dofs, roots = handscene.grasp_poses(model, 60)
    at = animation.sample(model, [frame / FPS])
    fitted = _tips(model, at.dofs_rad[0], rigid_transform(at.positions_m[0], at.quaternions_wxyz[0]))
    return float(np.linalg.norm(fitted - _tips(model, dofs[FIRST + frame], roots[FIRST + frame]), axis=1).max())


def test_a_span_is_refitted_from_the_corrected_marks_and_the_other_keys_stay(take: Path) -> None:
    model, out = handscene.hand(), take / "new.anim.json"
    status, printed, err = _track(take, "--refit", "2:3", "--animation", str(take / "old.anim.json"),
                                  "--out", str(out), "--json")  # fmt: skip
    assert status == 0, err
    result = json.loads(printed)
    assert result["refitted"] == [[2, 3]] and sorted(result["residual_px"]) == ["2", "3"]
    old, new = load_animation(take / "old.anim.json"), load_animation(out)
    for frame in WRONG:
        before, after = _worst_tip_error_m(model, old, frame), _worst_tip_error_m(model, new, frame)
        assert before > 0.008 and after < 0.008, (frame, before, after)  # the hand-fit tests' stated tolerance
    kept = 2 / FPS - 1e-9
    for name, track in old.dofs.items():
        inside = new.dofs[name].times_s < kept
        np.testing.assert_array_equal(new.dofs[name].times_s[inside], track.times_s[track.times_s < kept])
        np.testing.assert_array_equal(new.dofs[name].values_rad[inside], track.values_rad[track.times_s < kept])
    assert old.root is not None and new.root is not None
    np.testing.assert_array_equal(new.root.positions_m[new.root.times_s < kept], old.root.positions_m[:2])


def test_bad_refit_input_is_one_line_and_nothing_is_written(take: Path) -> None:
    model = handscene.hand()
    rootless = take / "rootless.anim.json"
    save_animation(Animation(model=model.name, fps=FPS, frame_count=FRAMES, dofs={}), rootless)
    short = take / "short.anim.json"
    save_animation(Animation(model=model.name, fps=FPS, frame_count=2,
                             dofs={BENT_DOF: Track(times_s=np.array([0.0, 0.02]), values_rad=np.array([0.1, 0.2]))},
                             root=RootTrack(times_s=np.array([0.0]), positions_m=np.zeros((1, 3)),
                                            quaternions_wxyz=np.array([[1.0, 0.0, 0.0, 0.0]]))), short)  # fmt: skip
    old = str(take / "old.anim.json")
    cases = {
        ("--refit", "4", "--animation", old): "--refit '4': expected frames 0 <= FIRST <= LAST <= 3 (the take's frames)",
        ("--refit", "3:1", "--animation", old): "--refit '3:1': expected frames 0 <= FIRST <= LAST <= 3",
        ("--refit", "1-2", "--animation", old): "--refit '1-2': expected FRAME or FIRST:LAST (frames, inclusive)",
        ("--refit", "0:2", "2:3", "--animation", old): "--refit 0:2 and 2:3 overlap: expected separate spans",
        ("--refit", "2",): "--refit: expected --animation ANIM.json, the fit to re-fit",
        ("--refit", "2", "--animation", old, "--start-pose", "x.json"): "--refit: --start-pose is not used",
        ("--refit", "2", "--animation", str(rootless)): f"--animation '{rootless}': no fit to start from",
        ("--refit", "1:3", "--animation", str(short)): f"--animation '{short}': no fit to start from at frame 2",
        (): "track: expected --start-pose POSE.json (or --refit FRAME[:FRAME] with --animation ANIM.json)",
    }  # fmt: skip
    for argv, message in cases.items():
        status, _, err = _track(take, *argv, "--out", str(take / "bad.anim.json"))
        lines = err.strip().splitlines()
        assert status == 1 and len(lines) == 1 and message in lines[0], (argv, err)
        assert not (take / "bad.anim.json").exists()
