"""The root's curves in the curve view under Xvfb: `root y` chosen on the timeline, drawn in
millimetres; a key dragged in value changes that key's y by the millimetres dragged (its x, z and
orientation, and the other keys, as they were), a key dragged in time moves the whole root key, each
undone and redone, keys boxed and offset by the millimetres typed; `root orientation` draws the three Euler angles, to look at."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from authoring import project as projects
from authoring.animation.tracks import RootTrack
from authoring.workbench.animation_section import section_of, with_section
from tests.authoring.workbench.scripted import assert_apart_and_inside, cli_project, launch, layout

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}
FPS = 25.0
FRAMES = (0, 2, 4)  # the root's keys
POSITIONS_M = [[0.01, 0.0, 0.3], [0.02, 0.01, 0.31], [0.015, -0.005, 0.3]]
QUATERNIONS = [[1.0, 0.0, 0.0, 0.0], [0.9, 0.1, 0.3, 0.2], [0.8, -0.2, 0.1, 0.5]]  # made unit by RootTrack
DRAGGED_MM = 6.0  # key 2 dragged up this much on `root y`
UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]


def _shot(name: str) -> dict[str, Any]:
    return {"screenshot": f"{name}.png"}


@pytest.fixture(scope="module")
def root_curves(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("root-curves")
    path = cli_project(folder, take, [], POSE)
    project = projects.load(path)
    section = section_of(project)
    assert section.animation is not None
    root = RootTrack(times_s=np.array(FRAMES) / FPS, positions_m=np.array(POSITIONS_M),
                     quaternions_wxyz=np.array(QUATERNIONS))  # fmt: skip
    projects.save(with_section(project, replace(section, animation=replace(section.animation, root=root))), path)
    y2_mm = POSITIONS_M[1][1] * 1000.0
    steps = [
        {"frames": 2}, {"key": "f3"}, {"click": "Curves"}, {"click": "track"}, {"click": "track root y"},
        _shot("root-y"),
        {"drag_curve": {"from": "curve key 2", "to": [2, y2_mm + DRAGGED_MM]}}, _shot("dragged"), *UNDO,
        _shot("undone"), *REDO, _shot("redone"),
        {"drag_curve": {"from": "curve key 4", "to": [5, POSITIONS_M[2][1] * 1000.0]}}, _shot("timed"), *UNDO,
        _shot("timed-undone"),
        {"drag_curve": {"from": [1.5, 17.5], "to": [4.5, -6.5]}}, {"click": "Offset values"}, _shot("offset"),  # 5 mm
        {"click": "track"}, {"click": "track root orientation"}, _shot("orientation"),
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def _root(folder: Path, shot: str) -> dict[str, Any]:
    """The root track as the layout file's project JSON holds it."""
    return layout(folder, shot)["project"]["animation"]["keys"]["root"]  # type: ignore[no-any-return]


def test_root_y_is_drawn_in_millimetres_with_its_keys_to_drag_and_no_handles(root_curves: Path) -> None:
    shot = layout(root_curves, "root-y")
    assert_apart_and_inside(shot["labels"]["curves"], shot["panels"]["curves"])
    labels = shot["labels"]["curves"]
    assert "root y (mm) over frames" in {label["text"] for label in labels}
    left = shot["panels"]["curves"][0] + 56.0  # the value labels' margin (gui.curves.AXIS_W)
    values = np.array(sorted(float(label["text"]) for label in labels if label["box"][2] <= left))
    steps = np.unique(np.round(np.diff(values), 9))
    assert steps.size == 1 and steps[0] in (1.0, 2.0, 5.0)  # round millimetres: -5 to 16 mm is not 1.2 "degrees"
    assert values.min() < 0.0 and values.max() >= 10.0
    assert {"curve key 0", "curve key 2", "curve key 4"} <= set(shot["widgets"])
    assert not any(w.startswith(("curve in", "curve out")) for w in shot["widgets"])  # drawn, not dragged
    assert {"key 2", "key 4"} <= set(shot["widgets"])  # the timeline's ticks: the root's keys (the DOFs' are at 0)


def test_a_root_y_key_dragged_changes_its_y_alone_by_the_millimetres_dragged(root_curves: Path) -> None:
    before, after = _root(root_curves, "root-y"), _root(root_curves, "dragged")
    expected = np.array(before["position_m"])
    expected[1, 1] += DRAGGED_MM / 1000.0
    np.testing.assert_allclose(after["position_m"], expected, atol=1e-9)
    assert after["position_m"][0] == before["position_m"][0] and after["position_m"][2] == before["position_m"][2]
    assert (after["position_m"][1][0], after["position_m"][1][2]) == (before["position_m"][1][0],
                                                                        before["position_m"][1][2])  # fmt: skip
    assert after["times_s"] == before["times_s"]
    # RootTrack makes its quaternions unit again on every edit: the last bit may differ, nothing more
    np.testing.assert_allclose(after["quaternion_wxyz"], before["quaternion_wxyz"], rtol=0, atol=1e-12)
    assert _root(root_curves, "undone") == before and _root(root_curves, "redone") == after
    assert layout(root_curves, "dragged")["status"].startswith("moved root y's keys at frames [2]")


def test_a_root_key_dragged_in_time_moves_the_whole_root_key(root_curves: Path) -> None:
    before, timed = _root(root_curves, "redone"), _root(root_curves, "timed")
    np.testing.assert_allclose(np.array(timed["times_s"]) * FPS, [0, 2, 5], atol=1e-9)
    np.testing.assert_allclose(timed["position_m"], before["position_m"], atol=1e-9)  # in time alone
    np.testing.assert_allclose(timed["quaternion_wxyz"], before["quaternion_wxyz"], rtol=0, atol=1e-12)  # went with it
    assert _root(root_curves, "timed-undone") == before


def test_keys_boxed_on_root_y_are_offset_by_the_millimetres_typed(root_curves: Path) -> None:
    before, offset = _root(root_curves, "timed-undone"), _root(root_curves, "offset")
    expected = np.array(before["position_m"])
    expected[1:, 1] += 0.005  # the field's 5, in the curve's millimetres
    np.testing.assert_allclose(offset["position_m"], expected, atol=1e-12)
    assert layout(root_curves, "offset")["status"] == "moved root y's keys at frames [2, 4] by 5 mm"


def test_root_orientation_draws_its_three_euler_angles_to_look_at(root_curves: Path) -> None:
    shot = layout(root_curves, "orientation")
    assert_apart_and_inside(shot["labels"]["curves"], shot["panels"]["curves"])
    texts = {label["text"] for label in shot["labels"]["curves"]}
    assert {"x (xyz)", "y (xyz)", "z (xyz)"} <= texts
    assert any(t.startswith("root orientation (deg, Euler xyz)") for t in texts)
    assert not any(w.startswith("curve key") for w in shot["widgets"]) and "curve view" in shot["widgets"]
    assert shot["project"] == layout(root_curves, "offset")["project"]
