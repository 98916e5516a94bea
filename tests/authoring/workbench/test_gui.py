"""The workbench window under Xvfb, driven by a scripted session in a child process.

The session: 8 calibration clicks in each view (at the object points' true
projections), a feature marked in both views of 3 frames and tracked one frame further by
Lucas-Kanade, 2 keys (the second after moving a joint slider and dragging the wrist), an undo and a
redo, a screenshot of each mode, and the window closed. The project file it leaves is checked, and
the same session run through the commands must give the same calibration and marks.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring import project as projects
from authoring.cli import main
from authoring.workbench.animation_section import section_of
from tests.authoring.workbench.scripted import WINDOW, assert_apart_and_inside, launch
from tests.authoring.workbench.synthetic import NAMES, OBJECT, SIZE, STIMULUS_ID, cameras, feature_xyz, write_take

pytestmark = pytest.mark.window

MARKED = (0, 2, 4)
SHOTS = ("calibration.png", "features.png", "pose.png")


def _uv(eye: int, xyz: np.ndarray) -> list[float]:
    return [float(c) for c in cameras()[eye].project(xyz)[0]]


def session() -> list[dict[str, Any]]:
    steps: list[dict[str, Any]] = [{"frames": 2}]
    for e, eye in enumerate(("left", "right")):
        steps.append({"click": "point P1"})
        steps += [{"click_image": {"eye": eye, "uv": _uv(e, OBJECT[i])}} for i in range(8)]
    steps += [
        {"click": "Calibrate left"},
        {"click": "Calibrate right"},
        {"key": "z", "keys": ["left_ctrl"]},
        {"key": "y", "keys": ["left_ctrl"]},
        {"screenshot": SHOTS[0]},
    ]
    steps += [
        {"key": "f2"},
        {"click": "Feature name"},
        {"key": "a", "keys": ["left_ctrl"]},
        {"text": "index_tip"},
        {"key": "enter"},
    ]
    for k, frame in enumerate(MARKED):
        if k:
            steps += [{"click": ">"}, {"click": ">"}]
        else:  # zoomed in on the tip: the clicks land on the same image pixels
            steps.append({"scroll_image": {"eye": "left", "uv": _uv(0, feature_xyz(frame))}, "dy": 3})
        steps.append({"click_image": {"eye": "left", "uv": _uv(0, feature_xyz(frame))}})
        if frame == MARKED[-1]:
            steps.append({"screenshot": SHOTS[1]})  # the right view shows the click's epipolar line
        steps.append({"click_image": {"eye": "right", "uv": _uv(1, feature_xyz(frame))}})
    steps += [
        {"click": "Track ahead (LK)"},
        {"key": "f3"},
        {"click": "|<"},
        {"click": "Set key"},
        {"click": ">|"},
        {"drag": "r_wrist_flexion", "to_fraction": 0.75},
        {"drag_image": {"eye": "left", "from": [160.0, 120.0], "to": [180.0, 110.0]}},
        {"click": "Set key"},
        {"screenshot": SHOTS[2]},
        {"close": True},
    ]
    return steps


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("workbench")
    write_take(folder)
    launch(folder, session(), ["--movie", STIMULUS_ID, "--catalog", "stimuli", "--object", "OBJECT.json"])
    return folder


def test_the_scripted_session_leaves_the_expected_project(run: Path) -> None:
    project = projects.load(run / "gui.json")
    assert project.source == projects.SourceMovie(movie=STIMULUS_ID, catalog="stimuli", layout=None, fps=25.0,
                                                  frame_count=6, image_size=SIZE)  # fmt: skip
    truth = cameras()
    for e, eye in enumerate(("left", "right")):
        corr = project.correspondences[eye]
        np.testing.assert_array_equal(corr.xyz, OBJECT[:8])
        np.testing.assert_allclose(corr.uv, truth[e].project(OBJECT[:8]), atol=1e-3)  # float32 window coordinates
        camera = project.camera(eye)
        assert camera is not None and project.cameras[eye]["rms_px"] < 1e-3
        np.testing.assert_allclose(camera.position, truth[e].position, atol=1e-5)
        assert abs(camera.fov_deg - truth[e].fov_deg) < 1e-3
    assert "stereo_prediction" in project.cameras["right"]  # the second eye calibrated knows the first
    marks = project.marks.of("index_tip")
    assert sorted({(m.frame, m.source) for m in marks}) == [(0, "manual"), (2, "manual"), (4, "manual"), (5, "lk")]
    for m in marks:
        tolerance = 1e-3 if m.source == "manual" else 0.3  # LK follows the textured tip to a fraction of a pixel
        np.testing.assert_allclose(m.uv, _uv(0 if m.eye == "left" else 1, feature_xyz(m.frame)), atol=tolerance)
        assert m.trusted
    section = section_of(project)
    assert section.animation is not None and section.model is None  # the default hand
    np.testing.assert_allclose(section.animation.dofs["r_wrist_flexion"].times_s, [0.0, 0.2])
    wrist = section.animation.dofs["r_wrist_flexion"].values_rad
    assert wrist[0] == 0.0 and wrist[1] > np.radians(20)  # the slider moved the second key's joint
    root = section.animation.root
    assert root is not None and np.allclose(root.positions_m[0], 0) and np.linalg.norm(root.positions_m[1]) > 1e-3


def _cli_session(
    folder: Path, uv: dict[tuple[str, int], list[float]], marks: dict[tuple[int, str], list[float]]
) -> projects.Project:
    path = str(folder / "cli.json")
    assert main(["project", "source", path, STIMULUS_ID, "--catalog", str(folder / "stimuli")]) == 0
    for eye in ("left", "right"):
        for i in range(8):
            assert main(["project", "match", path, "--eye", eye, "--object", str(folder / "OBJECT.json"), "--point",
                         NAMES[i], "--uv", *map(str, uv[eye, i])]) == 0  # fmt: skip
        assert main(["calibrate", "--project", path, "--eye", eye]) == 0
    for (frame, eye), at in marks.items():
        assert (
            main(["features", "mark", path, "index_tip", "--frame", str(frame), "--eye", eye, "--uv", *map(repr, at)])
            == 0
        )
    assert main(["features", "propagate", path, "index_tip", "--from", "4", "--to", "5", "--movie", STIMULUS_ID,
                 "--catalog", str(folder / "stimuli")]) == 0  # fmt: skip
    return projects.load(path)


def test_the_same_session_through_the_commands_gives_the_same_calibration_and_marks(run: Path, tmp_path: Path) -> None:
    gui = projects.load(run / "gui.json")
    shutil.copytree(run / "stimuli", tmp_path / "stimuli")
    shutil.copy(run / "OBJECT.json", tmp_path / "OBJECT.json")
    # the clicks the GUI recorded, typed as commands: the very same cameras and marks
    recorded = {(eye, i): gui.correspondences[eye].uv[i].tolist() for eye in ("left", "right") for i in range(8)}
    manual = {(m.frame, m.eye): list(m.uv) for m in gui.marks.marks if m.source == "manual"}
    cli = _cli_session(tmp_path, recorded, manual)
    for eye in ("left", "right"):
        assert cli.cameras[eye] == gui.cameras[eye]
    assert cli.marks == gui.marks
    # the intended clicks (exact projections) as commands: the same calibration within the clicks' rounding
    exact_dir = tmp_path / "exact"
    shutil.copytree(tmp_path / "stimuli", exact_dir / "stimuli")
    shutil.copy(tmp_path / "OBJECT.json", exact_dir / "OBJECT.json")
    truth = cameras()
    exact = {(eye, i): _uv(e, OBJECT[i]) for e, eye in enumerate(("left", "right")) for i in range(8)}
    intended = {(f, eye): _uv(e, feature_xyz(f)) for f in MARKED for e, eye in enumerate(("left", "right"))}
    by_cli = _cli_session(exact_dir, exact, intended)
    for eye in ("left", "right"):
        a, b = by_cli.camera(eye), gui.camera(eye)
        assert a is not None and b is not None
        np.testing.assert_allclose(a.position, b.position, atol=1e-5)
        np.testing.assert_allclose(a.euler_deg, b.euler_deg, atol=1e-3)
        assert abs(a.fov_deg - b.fov_deg) < 1e-3 and truth[0].image_size == a.image_size
    assert [(m.frame, m.eye, m.source) for m in by_cli.marks.marks] == [
        (m.frame, m.eye, m.source) for m in gui.marks.marks
    ]
    np.testing.assert_allclose([m.uv for m in by_cli.marks.marks], [m.uv for m in gui.marks.marks], atol=1e-2)


def test_a_screenshot_of_each_mode_is_read_back_from_the_window(run: Path) -> None:
    pictures = {name: cv2.imread(str(run / "shots" / name)) for name in SHOTS}
    for name, picture in pictures.items():
        assert picture is not None and picture.shape == (WINDOW[1], WINDOW[0], 3), name
        assert picture.std() > 10, f"{name} is blank"
    for name in SHOTS:  # the labels drawn (the object points' names, the feature's) never overlap
        layout = json.loads((run / "shots" / name.replace(".png", ".layout.json")).read_text())
        for eye, labels in layout["labels"].items():
            assert_apart_and_inside(labels, layout["panels"][eye])
    assert len(json.loads((run / "shots" / "calibration.layout.json").read_text())["labels"]["left"]) == 8
    # the mode panels differ, and the pose mode draws the model over the movie
    assert not np.array_equal(pictures["calibration.png"], pictures["features.png"])
    views = (slice(80, 340), slice(10, 360))  # the left eye view, top rows
    assert np.abs(pictures["pose.png"][views].astype(int) - pictures["features.png"][views].astype(int)).mean() > 2


@pytest.fixture(scope="module")
def timeline_run(run: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The first session's project reopened: a tip's goal dragged onto the feature (snap, live IK) and
    keyed, then preview, play, warp, retarget, undo, export."""
    folder = tmp_path_factory.mktemp("timeline")
    for name in ("stimuli", "OBJECT.json", "gui.json"):
        (shutil.copytree if (run / name).is_dir() else shutil.copy)(run / name, folder / name)
    project = projects.load(folder / "gui.json")
    tip = _tips(project, 2)[TIP]
    camera = project.camera("left")
    assert camera is not None
    steps: list[dict[str, Any]] = [
        {"frames": 2},
        {"key": "f3"},
        {"click": "key strip"},
        {"click": "|<"},
        {"click": ">"},
        {"click": ">"},
        {
            "drag_image": {
                "eye": "left",
                "from": [float(c) for c in camera.project(tip)[0]],
                "to": _uv(0, feature_xyz(2)),
            }
        },
        {"click": "Set key"},
        {"click": "Render preview"},
        {"frames": 2},
        {"screenshot": "preview.png"},
        {"click": "Close preview"},
        {"click": "|<"},
        {"click": "Play"},
        {"frames": 12},
        {"click": "Time warp x"},
        {"click": "Retarget"},
        {"key": "z", "keys": ["left_ctrl"]},
        {"click": "Export to catalog"},
        {"frames": 2},
        {"screenshot": "timeline.png"},
        {"close": True},
    ]
    launch(folder, steps, [])
    return folder


TIP = "r_index_distal_tip"


def _tips(project: projects.Project, frame: int) -> dict[str, np.ndarray]:
    from authoring.model.fk import Kinematics
    from authoring.workbench import posing

    model = posing.model_of(project, "gui.json")
    pose = posing.pose_at(project, model, frame)
    tips = Kinematics(model, nodes="tips").tips(pose.dofs_rad, pose.world_from_model()).reshape(-1, 3)
    return dict(zip(model.tips, tips, strict=True))


def test_a_dragged_tip_goal_snaps_to_the_feature_and_the_solver_keys_it_there(run: Path, timeline_run: Path) -> None:
    before, after = projects.load(run / "gui.json"), projects.load(timeline_run / "gui.json")
    assert dict(section_of(after).snaps) == {TIP: "index_tip"}
    goal = feature_xyz(2)  # the feature's spline passes through its marks: frame 2 was marked
    missed_before = np.linalg.norm(_tips(before, 2)[TIP] - goal)
    missed_after = np.linalg.norm(_tips(after, 2)[TIP] - goal)
    assert missed_after < 0.5 * missed_before  # the key at frame 2 holds the live IK's pose


def test_the_timeline_previews_plays_warps_undoes_and_exports(run: Path, timeline_run: Path) -> None:
    before = section_of(projects.load(run / "gui.json")).animation
    after = section_of(projects.load(timeline_run / "gui.json"))
    assert before is not None and after.animation is not None
    # warped 1.5x (6 frames -> 9, whole frames: a scale of 1.6), then the retarget undone: the right hand's tracks
    assert after.model is None and after.animation.frame_count == 9
    assert set(after.animation.dofs) == set(before.dofs)
    assert after.animation.dofs["r_wrist_flexion"].times_s[-1] == pytest.approx(0.32)
    listed = (timeline_run / "stimuli" / "catalog.toml").read_text()
    assert "workbench-render" in listed and (timeline_run / "stimuli" / "workbench-render.stim.toml").is_file()
    assert (timeline_run / "gui.scene" / "SCENE.toml").is_file()  # the scene the renders used, beside the project
    preview = cv2.imread(str(timeline_run / "shots" / "preview.png"))
    assert preview is not None and preview.std() > 10
