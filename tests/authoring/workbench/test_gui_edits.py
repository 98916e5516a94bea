"""The window's edits that were missing, each done, undone and redone in one scripted session under Xvfb.

On a project made with the commands (`scripted.cli_project`): the match of any object point removed
(not only the last); a calibration with options (the paper's method, radial distortion); a propagated (LK) mark confirmed by a click on it, a mark dragged to a new
pixel; an export to a catalog that lists the id already asks first (cancel keeps the stimulus,
replace renders over it). Every edit is followed by an undo and a redo; the layout each screenshot
writes holds the project as the window had it, so the test sees each state.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring import project as projects
from protocol.stimulus import read_manifest
from tests.authoring.workbench.scripted import cli_project, launch, layout
from tests.authoring.workbench.synthetic import OBJECT, cameras, feature_xyz

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}
TIP = [float(c) for c in cameras()[0].project(feature_xyz(0))[0]]
LK = [float(c) for c in cameras()[0].project(feature_xyz(1))[0]]
MOVED_BY = (6.0, 4.0)
UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]


def _shot(name: str) -> dict[str, Any]:
    return {"screenshot": f"{name}.png"}


@pytest.fixture(scope="module")
def edited(take: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    folder = tmp_path_factory.mktemp("edits")
    marks = [
        {"feature": "tip", "frame": 0, "eye": "left", "uv": TIP},
        {"feature": "tip", "frame": 1, "eye": "left", "uv": LK, "source": "lk", "trusted": False, "note": "fb 1.3 px"},
    ]
    cli_project(folder, take, marks, POSE)
    steps = [
        {"frames": 2},
        {"click": "point P3"},
        {"click": "Remove left match"}, _shot("unmatched"), *UNDO, _shot("unmatched-undone"), *REDO,
        {"click": "Calibration options"}, {"click": "method"}, {"click": "method paper"},
        {"click": "distortion k1 k2"}, {"click": "Calibrate left"}, _shot("calibrated"), *UNDO,
        _shot("calibrated-undone"), *REDO,
        {"key": "f2"},
        {"click": ">"},
        {"click_image": {"eye": "left", "uv": LK}}, _shot("confirmed"), *UNDO, _shot("confirmed-undone"), *REDO,
        {"click": "<"},
        {"drag_image": {"eye": "left", "from": TIP, "to": [TIP[0] + MOVED_BY[0], TIP[1] + MOVED_BY[1]]}},
        _shot("moved"), *UNDO, _shot("moved-undone"), *REDO,
        {"click": "Export to catalog"},
        {"frames": 2},
        {"click": "Time warp x"},
        {"click": "Export to catalog"}, _shot("asked"),
        {"click": "Cancel"}, _shot("cancelled"),
        {"click": "Export to catalog"},
        {"click": "Replace"},
        {"frames": 2}, *UNDO, *REDO,
        {"close": True},
    ]  # fmt: skip
    stderr = launch(folder, steps, ["--object", "OBJECT.json"], "grasp.project.json", log_info=True)
    return folder, stderr


def _project(folder: Path, shot: str) -> projects.Project:
    return projects.from_json(layout(folder, shot)["project"])


def test_any_match_is_removed_and_the_removal_undone_and_redone(edited: tuple[Path, str]) -> None:
    folder, _ = edited
    after, undone = _project(folder, "unmatched"), _project(folder, "unmatched-undone")
    final = projects.load(folder / "grasp.project.json")
    np.testing.assert_array_equal(undone.correspondences["left"].xyz, OBJECT)
    for project in (after, final):
        np.testing.assert_array_equal(project.correspondences["left"].xyz, np.delete(OBJECT, 2, axis=0))  # P3 gone
        np.testing.assert_array_equal(project.correspondences["right"].xyz, OBJECT)  # the other eye untouched


def test_a_click_confirms_an_lk_mark_and_a_drag_moves_a_mark(edited: tuple[Path, str]) -> None:
    folder, _ = edited
    lk = [_project(folder, shot).marks.get("tip", 1, "left") for shot in ("confirmed", "confirmed-undone")]
    assert lk[0] is not None and (lk[0].source, lk[0].trusted, lk[0].uv) == ("manual", True, pytest.approx(LK))
    assert lk[1] is not None and (lk[1].source, lk[1].trusted) == ("lk", False)
    moved, back = (_project(folder, shot).marks.get("tip", 0, "left") for shot in ("moved", "moved-undone"))
    assert moved is not None and back is not None
    np.testing.assert_allclose(moved.uv, np.add(TIP, MOVED_BY), atol=1e-3)
    np.testing.assert_allclose(back.uv, TIP, atol=1e-9)
    final = projects.load(folder / "grasp.project.json").marks
    assert final.get("tip", 1, "left").source == "manual"  # type: ignore[union-attr]
    np.testing.assert_allclose(final.get("tip", 0, "left").uv, np.add(TIP, MOVED_BY), atol=1e-3)  # type: ignore[union-attr]


def test_an_export_over_a_listed_stimulus_asks_first(edited: tuple[Path, str]) -> None:
    folder, stderr = edited
    asked = layout(folder, "asked")
    assert {"Replace", "Cancel"} <= set(asked["widgets"]) and "replace it?" in asked["status"]
    assert "left as it was" in layout(folder, "cancelled")["status"]
    assert stderr.count("exported ") == 2, stderr  # the first export and the replacement; not the cancelled one
    manifest = read_manifest(folder / "stimuli" / "workbench-render.stim.toml")
    assert manifest.frame_count == 9  # the replacement rendered the warped keys (6 frames x 1.5)


def test_calibrate_uses_the_options_set_in_the_window(edited: tuple[Path, str]) -> None:
    folder, _ = edited
    options = layout(folder, "calibrated")["widgets"]
    assert {"fix principal point", "distortion k1 k2", "fit pixel aspect", "pixel aspect"} <= set(options)
    after, before = (_project(folder, shot).cameras["left"] for shot in ("calibrated", "calibrated-undone"))
    assert after["method"] == "paper" and before["method"] == "fast"  # `authoring calibrate`'s default before
    assert after["n_points"] == len(OBJECT) - 1  # the matches left after the removal
    assert set(after["distortion"]) >= {"k1", "k2"} and not any(before.get("distortion", {}).values())
    assert projects.load(folder / "grasp.project.json").cameras["left"]["method"] == "paper"
