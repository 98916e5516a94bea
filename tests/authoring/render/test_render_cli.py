"""`authoring render` as a user runs it: the JSON summary, the preview, and bad input refused with one
line naming the file and key, with nothing written to the catalog."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import pytest

from authoring.animation.io import load_animation, save_animation
from authoring.animation.tracks import Track
from authoring.cli import main
from protocol.stimulus import read_catalog

pytestmark = pytest.mark.gl


def _example(tmp_path: Path, frames: int = 5) -> Path:
    assert main(["render", "--example", str(tmp_path / "scene"), "--example-frames", str(frames)]) == 0
    scene = tmp_path / "scene" / "SCENE.toml"
    scene.write_text(scene.read_text(encoding="utf-8").replace("[768, 288]", "[192, 72]"), encoding="utf-8")
    return scene


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    status = main(["render", *argv, "--json"])
    out, err = capsys.readouterr()
    return status, out, err


def test_render_prints_one_json_summary_and_adds_a_verified_stimulus(
    gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scene = _example(tmp_path)
    capsys.readouterr()
    catalog = tmp_path / "catalog"
    status, out, err = _run(capsys, str(scene), "--catalog", str(catalog), "--id", "grasp-01", "--frame-range", "1:4")
    assert status == 0, err
    summary = json.loads(out)
    assert summary["id"] == "grasp-01" and summary["frames"] == 3 and summary["eye_size"] == [192, 72]
    assert summary["fps"] == 50.0 and summary["bytes"] > 0 and summary["pairs_per_second"] > 0
    assert set(summary) >= {"seconds", "pairs_per_second", "bytes"}
    assert read_catalog(catalog).ids == ("grasp-01",)
    assert main(["catalog", "verify", str(catalog)]) == 0
    # the same id again is refused before anything is drawn; --overwrite replaces it
    status, _, err = _run(capsys, str(scene), "--catalog", str(catalog), "--id", "grasp-01")
    assert status == 1 and "lists 'grasp-01' already: pass --overwrite" in err
    status, out, _ = _run(capsys, str(scene), "--catalog", str(catalog), "--id", "grasp-01", "--overwrite")
    assert status == 0 and json.loads(out)["frames"] == 5


def test_preview_writes_both_eyes_side_by_side(gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = _example(tmp_path)
    capsys.readouterr()
    status, out, err = _run(capsys, str(scene), "--preview", str(tmp_path / "look.png"), "--frame", "4")
    assert status == 0, err
    picture = cv2.imread(str(tmp_path / "look.png"))
    assert picture.shape == (72, 384, 3)
    assert json.loads(out)["frame"] == 4
    status, _, err = _run(capsys, str(scene), "--preview", str(tmp_path / "x.png"), "--frame", "5")
    assert status == 1 and "--frame 5: expected 0..4" in err


def _break(scene: Path, how: str) -> str:
    """Make one kind of bad input; returns the text the one-line error must contain."""
    folder = scene.parent
    text = scene.read_text(encoding="utf-8")
    if how == "unknown model":
        scene.write_text(text.replace('model = "hand-right"', 'model = "hand-middle"'), encoding="utf-8")
        return "[actor #1] model: model"
    if how == "missing camera":
        (folder / "right.cam.json").unlink()
        return "[cameras] right: reading camera file"
    if how == "dof outside its limits":
        animation = load_animation(folder / "grasp.anim.json")
        tracks = dict(animation.dofs)
        tracks["r_index_flexion2"] = Track(times_s=[0.0, 0.08], values_rad=[0.1, 2.5])  # 143 deg, limit 100
        save_animation(type(animation)(model=animation.model, fps=animation.fps, frame_count=animation.frame_count,
                                       dofs=tracks, root=animation.root), folder / "grasp.anim.json")  # fmt: skip
        return "dof 'r_index_flexion2' key at 0.08 s is 143.239 deg: expected within its limits [0, 100] deg"
    if how == "eye size of another aspect":
        scene.write_text(text.replace("[192, 72]", "[192, 96]"), encoding="utf-8")
        return "eye_size 192x96 does not match the cameras' aspect (image size 768x288)"
    if how == "unreadable texture":
        scene.write_text(text.replace("roughness = 0.4", 'roughness = 0.4, texture = "nothing.png"'), encoding="utf-8")
        return "texture"
    raise AssertionError(how)


@pytest.mark.parametrize(
    "how",
    ["unknown model", "missing camera", "dof outside its limits", "eye size of another aspect", "unreadable texture"],
)
def test_bad_input_is_one_line_naming_file_and_key_and_nothing_is_written(
    gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str], how: str
) -> None:
    scene = _example(tmp_path)
    expected = _break(scene, how)
    capsys.readouterr()
    catalog = tmp_path / "catalog"
    status, out, err = _run(capsys, str(scene), "--catalog", str(catalog), "--id", "bad")
    assert status == 1 and out == ""
    assert err.count("\n") == 1 and err.startswith("authoring render: ") and "Traceback" not in err
    assert expected in err and (str(scene) in err or str(scene.parent) in err)
    assert not catalog.exists() or list(catalog.iterdir()) == []


def test_the_command_line_says_what_is_missing(gl_ctx: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = _example(tmp_path)
    for argv, message in (
        ((), "expected SCENE.toml"),
        ((str(scene),), "expected --catalog DIR and --id ID"),
        (
            (str(scene), "--catalog", str(tmp_path / "c"), "--id", "x", "--frame-range", "3:9"),
            "--frame-range '3:9': expected A:B",
        ),
        ((str(scene), "--catalog", str(tmp_path / "c"), "--id", "no spaces"), "id = 'no spaces': expected an id of"),
    ):
        status, _, err = _run(capsys, *argv)
        assert status == 1 and message in err and err.count("\n") == 1, err
    assert not (tmp_path / "c").exists()
