"""`authoring project import` / `export`: every file the commands make goes into a project and back out.

The synthetic take is calibrated, marked and keyed through the commands (as docs/animator.md does),
each file imported into a fresh project, exported again and compared with what the command wrote:
the cameras and matches bit for bit, marks and keys exactly, tracks to the projection's rounding.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.io import animation_to_json, load_animation
from authoring.cli import main
from authoring.tracking.features import feature_points
from authoring.workbench.animation_section import section_of
from tests.authoring.workbench.synthetic import FPS, FRAMES, OBJECT, SIZE, STIMULUS_ID, cameras, feature_xyz

MARKED = (0, 2, 5)
POSE = {"root": {"position": [0.01, -0.02, 0.03], "quaternion": [1.0, 0.0, 0.0, 0.0]},
        "dofs": {"r_index_flexion1": 0.6, "r_wrist_flexion": -0.2}}  # fmt: skip


def _run(*argv: str) -> None:
    assert main(list(argv)) == 0, argv


def _uv(eye: int, xyz: np.ndarray) -> list[float]:
    return [round(float(c), 3) for c in cameras()[eye].project(xyz)[0]]


@pytest.fixture(scope="module")
def made(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with what the commands make: cameras, matches, marks, an animation, its variants."""
    folder = tmp_path_factory.mktemp("made")
    shutil.copytree(take / "stimuli", folder / "stimuli")
    for e, eye in enumerate(("left", "right")):
        points = [{"xyz": p.tolist(), "uv": _uv(e, p)} for p in OBJECT]
        (folder / f"{eye}.points.json").write_text(json.dumps({"image_size": list(SIZE), "points": points}))
        _run("calibrate", str(folder / f"{eye}.points.json"), "--out", str(folder / f"{eye}.cam.json"))
    marks = [{"feature": "index_tip", "frame": f, "eye": eye, "uv": _uv(e, feature_xyz(f))}
             for f in MARKED for e, eye in enumerate(("left", "right"))]  # fmt: skip
    (folder / "marks.json").write_text(json.dumps({"marks": marks}))
    (folder / "pose.json").write_text(json.dumps(POSE))
    anim = str(folder / "keys.anim.json")
    _run("animate", "new", "--model", "hand-right", "--fps", str(FPS), "--frame-count", str(FRAMES), "--out", anim)
    _run("animate", "key", anim, str(folder / "pose.json"), "--time-s", "0")
    _run("animate", "key", anim, str(folder / "pose.json"), "--time-s", "0.12")
    _run("warp", "time", anim, "--scale", "2", "--out", str(folder / "slow.anim.json"))
    _run("animate", "retarget", anim, "--model", "hand-left", "--rename-prefix", "r_:l_", "--out",
         str(folder / "left.anim.json"))  # fmt: skip
    return folder


def _project(made: Path, name: str) -> str:
    path = str(made / name)
    _run("project", "source", path, STIMULUS_ID, "--catalog", str(made / "stimuli"))
    return path


def _calibrated(made: Path, name: str) -> str:
    path = _project(made, name)
    for eye in ("left", "right"):
        _run("project", "import", path, "camera", str(made / f"{eye}.cam.json"), "--eye", eye)
    return path


def test_cameras_and_matches_go_in_and_come_out_as_the_commands_wrote_them(made: Path) -> None:
    path = _calibrated(made, "cameras.json")
    for eye in ("left", "right"):
        _run("project", "import", path, "matches", str(made / f"{eye}.points.json"), "--eye", eye)
        project = projects.load(path)
        assert project.cameras[eye] == json.loads((made / f"{eye}.cam.json").read_text())
        np.testing.assert_array_equal(project.correspondences[eye].xyz, OBJECT)
        _run("project", "export", path, "camera", str(made / f"{eye}.out.cam.json"), "--eye", eye)
        _run("project", "export", path, "matches", str(made / f"{eye}.out.points.json"), "--eye", eye)
        assert json.loads((made / f"{eye}.out.cam.json").read_text()) == project.cameras[eye]
        assert json.loads((made / f"{eye}.out.points.json").read_text()) == json.loads(
            (made / f"{eye}.points.json").read_text()
        )
    # the exported matches calibrate to the same camera as the original ones
    _run("calibrate", str(made / "left.out.points.json"), "--out", str(made / "again.cam.json"))
    assert json.loads((made / "again.cam.json").read_text()) == json.loads((made / "left.cam.json").read_text())


def test_marks_round_trip_with_their_source_trust_and_note(made: Path) -> None:
    path = _calibrated(made, "marks.json.project")
    _run("project", "import", path, "marks", str(made / "marks.json"))
    _run("features", "propagate", path, "index_tip", "--from", "5", "--to", "4", "--movie", STIMULUS_ID,
         "--catalog", str(made / "stimuli"))  # fmt: skip
    first = projects.load(path)
    assert {m.source for m in first.marks.marks} == {"manual", "lk"}
    _run("project", "export", path, "marks", str(made / "all.marks.json"))
    again = _project(made, "marks-again.json")
    _run("project", "import", again, "marks", str(made / "all.marks.json"))
    assert projects.load(again).marks == first.marks
    _run("features", "import", again, str(made / "all.marks.json"))  # the same file is features import's
    assert projects.load(again).marks == first.marks


def test_tracks_come_in_as_marks_that_triangulate_back_to_the_samples(made: Path) -> None:
    path = _calibrated(made, "tracks.json")
    _run("project", "import", path, "marks", str(made / "marks.json"))
    for suffix, digits_m in (("json", 1e-7), ("csv", 1e-6)):  # the CSV's x_m, y_m, z_m have 6 decimals
        out = made / f"traj.{suffix}"
        _run("project", "export", path, "tracks", str(out))
        target = _calibrated(made, f"tracks-{suffix}.json")
        _run("project", "import", target, "tracks", str(out))
        imported = projects.load(target)
        points = feature_points(imported.marks, "index_tip", *(imported.camera(e) for e in ("left", "right")))
        assert points.frames.tolist() == list(range(MARKED[0], MARKED[-1] + 1))  # every whole frame sampled
        truth = [feature_xyz(f) for f in MARKED]
        np.testing.assert_allclose(points.xyz[list(MARKED)], truth, atol=2e-5)  # the marks' rounding, 1e-3 px
        samples = json.loads((made / "traj.json").read_text())["features"]["index_tip"]["samples"]
        np.testing.assert_allclose(points.xyz, samples["xyz_m"], atol=digits_m)
    # FEATURES.json of animate solve: a point or null per frame
    solve_input = {"fps": FPS, "features": {"tip": [feature_xyz(0).tolist(), None, feature_xyz(2).tolist()]}}
    (made / "features.json").write_text(json.dumps(solve_input))
    _run("project", "import", path, "tracks", str(made / "features.json"))
    assert sorted({m.frame for m in projects.load(path).marks.of("tip")}) == [0, 2]


def _keys(animation: Any) -> dict[str, Any]:
    return {k: v for k, v in animation_to_json(animation).items() if k != "model"}


@pytest.mark.parametrize(("name", "model"), [("keys", "hand-right"), ("slow", "hand-right"), ("left", "hand-left")])
def test_an_animation_warp_or_retarget_becomes_the_projects_keys_and_goes_out_again(
    made: Path, name: str, model: str
) -> None:
    path = _project(made, f"anim-{name}.json")
    _run("project", "import", path, "animation", str(made / f"{name}.anim.json"))
    section = section_of(projects.load(path))
    written = load_animation(made / f"{name}.anim.json")
    assert section.model == model and section.animation is not None
    assert _keys(section.animation) == _keys(written)
    _run("project", "export", path, "animation", str(made / f"{name}.out.anim.json"))
    assert animation_to_json(load_animation(made / f"{name}.out.anim.json")) == animation_to_json(written)


def test_a_scene_brings_its_cameras_keys_and_background_and_the_exported_scene_comes_back(made: Path) -> None:
    path = _calibrated(made, "scene.json")
    _run("project", "import", path, "animation", str(made / "keys.anim.json"))
    _run("project", "export", path, "scene", str(made / "scene-out"))
    assert (made / "scene-out" / "SCENE.toml").is_file()
    target = str(made / "elsewhere" / "from-scene.json")
    (made / "elsewhere").mkdir()
    _run("project", "import", target, "scene", str(made / "scene-out" / "SCENE.toml"))
    a, b = projects.load(path), projects.load(target)
    assert b.cameras == a.cameras and b.animation == a.animation  # the keys and their model, as JSON
    assert b.source is not None and a.source is not None
    assert (b.source.fps, b.source.frame_count, b.source.image_size) == (a.source.fps, a.source.frame_count, SIZE)
    assert b.catalog_path(target) is not None and b.catalog_path(target).resolve() == (made / "stimuli").resolve()  # type: ignore[union-attr]


def test_wrong_input_is_refused_in_one_line(made: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _project(made, "refusals.json")
    fast = str(made / "fast.anim.json")
    _run("animate", "new", "--model", "hand-right", "--fps", "50", "--frame-count", "3", "--out", fast)
    capsys.readouterr()
    cases = [
        (["project", "import", path, "camera", str(made / "left.cam.json")], "which eye"),
        (["project", "import", path, "animation", fast], "50 fps, the project's source movie 25 fps"),
        (["project", "import", path, "tracks", str(made / "marks.json")], "calibrate them first"),
        (["project", "export", path, "animation", str(made / "none.anim.json")], "no keys yet"),
        (["project", "import", path, "marks", str(made / "pose.json")], 'expected {"marks"'),
    ]
    for argv, said in cases:
        assert main(argv) == 1
        err = capsys.readouterr().err.strip()
        assert said in err and len(err.splitlines()) == 1 and "Traceback" not in err, err
