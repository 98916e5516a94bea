"""The workbench's actions as commands: `authoring project`, `authoring keyframes`, `calibrate --project`;
bad input is one line and exit 1."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from authoring import project as projects
from authoring.cli import main
from authoring.workbench.animation_section import ROOT, key_times, section_of
from tests.authoring.workbench.synthetic import FRAMES, NAMES, OBJECT, SIZE, STIMULUS_ID, cameras, feature_xyz


@pytest.fixture
def folder(take: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)  # paths given relative to the working folder are stored relative to the project's
    shutil.copytree(take / "stimuli", tmp_path / "stimuli")
    shutil.copy(take / "OBJECT.json", tmp_path / "OBJECT.json")
    return tmp_path


def _calibrated(folder: Path) -> str:
    path = str(folder / "p.json")
    assert main(["project", "source", path, STIMULUS_ID, "--catalog", "stimuli"]) == 0
    for e, eye in enumerate(("left", "right")):
        for i in range(8):
            uv = cameras()[e].project(OBJECT[i])[0]
            assert main(["project", "match", path, "--eye", eye, "--object", str(folder / "OBJECT.json"),
                         "--point", NAMES[i], "--uv", repr(float(uv[0])), repr(float(uv[1]))]) == 0  # fmt: skip
        assert main(["calibrate", "--project", path, "--eye", eye]) == 0
    return path


def test_a_project_is_calibrated_from_its_own_matches(folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _calibrated(folder)
    project = projects.load(path)
    assert project.source is not None and project.source.catalog == "stimuli" and project.source.image_size == SIZE
    for e, eye in enumerate(("left", "right")):
        np.testing.assert_allclose(project.camera(eye).position, cameras()[e].position, atol=1e-7)  # type: ignore[union-attr]
    capsys.readouterr()
    assert main(["project", "show", path, "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert len(shown["eyes"]["left"]["matches"]) == 8 and shown["eyes"]["right"]["calibrated"]
    assert main(["project", "unmatch", path, "--eye", "left", "--index", "7"]) == 0
    assert len(projects.load(path).correspondences["left"].xyz) == 7
    assert main(["project", "show", path]) == 0
    assert "left: 7 matches, calibrated" in capsys.readouterr().out


def test_keys_snaps_and_the_inverse_technique_as_commands(folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _calibrated(folder)
    for f in (0, 2, 4):
        for e, eye in enumerate(("left", "right")):
            u, v = cameras()[e].project(feature_xyz(f))[0]
            assert (
                main(
                    [
                        "features",
                        "mark",
                        path,
                        "tip",
                        "--frame",
                        str(f),
                        "--eye",
                        eye,
                        "--uv",
                        repr(float(u)),
                        repr(float(v)),
                    ]
                )
                == 0
            )
    assert main(["keyframes", "key", path, "--frame", "0"]) == 0  # the rest pose
    pose_file = folder / "pose.json"
    assert main(["keyframes", "pose", path, "--frame", "0", "--out", str(pose_file)]) == 0
    pose = json.loads(pose_file.read_text())
    pose["root"]["position"] = [0.01, 0.0, 0.0]
    pose_file.write_text(json.dumps(pose))
    assert main(["keyframes", "key", path, "--frame", "5", "--pose", str(pose_file)]) == 0
    assert main(["keyframes", "move", path, "--frame", "5", "--to", "4", "--dof", ROOT]) == 0
    times = key_times(section_of(projects.load(path)).animation)
    assert times[ROOT] == (0.0, 0.16) and times["r_wrist_flexion"] == (0.0, 0.2)
    assert main(["keyframes", "unkey", path, "--frame", "5"]) == 0
    assert key_times(section_of(projects.load(path)).animation)["r_wrist_flexion"] == (0.0,)
    assert main(["keyframes", "snap", path, "r_index_distal_tip", "tip"]) == 0
    capsys.readouterr()
    assert main(["keyframes", "solve", path, "--frame", "2", "--key"]) == 0
    solved = json.loads(capsys.readouterr().out)
    assert solved["keyed"] and set(solved["residual_m"]) == {"r_index_distal_tip"}
    assert main(["keyframes", "warp", path, "--scale", "2"]) == 0
    assert projects.load(path).animation["keys"]["frame_count"] == 2 * (FRAMES - 1) + 1
    assert main(["keyframes", "retarget", path, "--model", "hand-left", "--rename-prefix", "r_:l_"]) == 0
    assert section_of(projects.load(path)).model == "hand-left"


@pytest.mark.gl
def test_a_project_scene_renders_over_its_movie(
    folder: Path, gl_ctx: object, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _calibrated(folder)
    assert main(["keyframes", "key", path, "--frame", "0"]) == 0
    assert main(["project", "scene", path, "--out", str(folder / "scene")]) == 0
    assert (
        main(["render", str(folder / "scene" / "SCENE.toml"), "--preview", str(folder / "look.png"), "--frame", "0"])
        == 0
    )
    import cv2

    picture = cv2.imread(str(folder / "look.png"))
    assert picture.shape == (SIZE[1], 2 * SIZE[0], 3)
    # the movie is behind the model: its gradient's corners, and a hand (skin colour) in the middle
    assert abs(int(picture[2, 2, 1]) - 50) < 8
    middle = picture[80:160, 100:220].reshape(-1, 3).astype(int)
    assert np.any((middle[:, 2] - middle[:, 0]) > 40)  # red above blue: skin, not the grey movie


@pytest.mark.parametrize(("argv", "message"), [
    (["project", "match", "{p}", "--eye", "left", "--uv", "1", "2"], "give --xyz X Y Z, or --point NAME"),
    (["project", "match", "{p}", "--eye", "left", "--uv", "1", "2", "--point", "P1"], "needs --object OBJECT.json"),
    (["project", "source", "{p}", "nothing.mkv"], "nothing.mkv"),
    (["keyframes", "unkey", "{p}", "--frame", "0"], "no keys yet"),
    (["keyframes", "solve", "{p}", "--frame", "0"], "no goals"),
    (["keyframes", "snap", "{p}", "r_index_distal_tip"], "give a FEATURE, or --clear"),
    (["calibrate", "--project", "{p}", "--eye", "left"], "no left matches to calibrate from"),
    (["calibrate", "points.json"], "expected --out CAMERA.json"),
    (["project", "scene", "{p}", "--out", "{d}/s"], "needs both cameras"),
])  # fmt: skip
def test_bad_input_is_one_line_and_exit_1(folder: Path, argv: list[str], message: str,
                                         capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    path = folder / "p.json"
    projects.save(
        projects.Project(source=projects.SourceMovie(movie="m.mkv", fps=25.0, frame_count=6, image_size=SIZE)), path
    )
    capsys.readouterr()
    assert main([a.format(p=path, d=folder) for a in argv]) == 1
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
