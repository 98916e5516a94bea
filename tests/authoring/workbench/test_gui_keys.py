"""The timeline's keys under Xvfb: one DOF keyed alone, keys selected by a click on their tick (not by
going to their frame), moved and deleted together, box-selected by a shift-drag and scaled apart, and a track's interpolation and tension edited,
each undone and redone; the layout each screenshot writes holds the project as the window had it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from authoring import project as projects
from authoring.workbench.animation_section import key_times, section_of
from tests.authoring.workbench.scripted import cli_project, launch, layout

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}
DOF = "r_wrist_flexion"
UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]


def _shot(name: str) -> dict[str, Any]:
    return {"screenshot": f"{name}.png"}


def _typed(field: str, text: str) -> list[dict[str, Any]]:
    return [{"click": field}, {"key": "a", "keys": ["left_ctrl"]}, {"text": text}, {"key": "enter"}]


@pytest.fixture(scope="module")
def keyed(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("keys")
    cli_project(folder, take, [], POSE)  # every DOF and the root keyed at frame 0
    steps = [
        {"frames": 2}, {"key": "f3"}, {"click": ">"}, {"click": ">"},
        {"drag": DOF, "to_fraction": 0.8},
        {"click": "track"}, {"click": f"track {DOF}"},
        {"click": "Key track"}, _shot("one"), *UNDO, _shot("one-undone"), *REDO,
        {"click": ">"}, {"click": ">"},  # frame 4: the key to move is picked on the strip, not by its frame
        {"click": "key 2"}, *_typed("move to", "3"),
        {"click": "Move key to"}, _shot("moved"), *UNDO, _shot("moved-undone"), *REDO,
        {"click": "interpolation"}, {"click": "interpolation kochanek-bartels"}, *_typed("tension", "0.5"),
        _shot("tcb"), *UNDO, _shot("tcb-undone"), *REDO,
        {"click": "key 3"}, {"click": "key 0", "keys": ["left_shift"]},
        {"click": "Delete key"}, _shot("deleted"), *UNDO, _shot("deleted-undone"), *REDO,
        {"click": "track"}, {"click": "track all"}, {"click": "|<"}, {"click": ">"}, {"click": ">"}, {"click": "Set key"},
        {"click": ">"}, {"click": "Set key"},  # keys of every track at frames 0, 2 and 3
        {"drag": "key strip", "from_fraction": 0.3, "to_fraction": 0.7, "keys": ["left_shift"]},  # a box over 2, 3
        {"click": "Scale keys x"}, _shot("scaled"), *UNDO, _shot("scaled-undone"), *REDO,
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "grasp.project.json")
    return folder


def _times(folder: Path, shot: str) -> dict[str, tuple[float, ...]]:
    return key_times(section_of(projects.from_json(layout(folder, shot)["project"])).animation)


def test_one_dof_is_keyed_alone(keyed: Path) -> None:
    one, undone = _times(keyed, "one"), _times(keyed, "one-undone")
    assert one[DOF] == (0.0, 0.08) and undone[DOF] == (0.0,)
    assert all(times == (0.0,) for name, times in one.items() if name != DOF)  # the root and the others: frame 0 only


def test_a_key_picked_on_the_strip_moves_and_picked_keys_are_deleted_together(keyed: Path) -> None:
    assert layout(keyed, "moved")["frame"] == 4  # the frame shown stayed: the key was picked by its tick
    assert _times(keyed, "moved")[DOF] == (0.0, 0.12) and _times(keyed, "moved-undone")[DOF] == (0.0, 0.08)
    assert DOF not in _times(keyed, "deleted")  # both its keys deleted: the DOF holds its rest value
    assert _times(keyed, "deleted-undone")[DOF] == (0.0, 0.12)
    assert _times(keyed, "deleted")["root"] == (0.0,)  # the other tracks keep their keys


def test_keys_box_selected_on_the_strip_are_scaled_apart(keyed: Path) -> None:
    assert layout(keyed, "scaled")["status"].startswith("scaled the keys at frames [2, 3] x2")
    assert _times(keyed, "scaled")["root"] == (0.0, 0.08, 0.16)  # 2 stays, 3 -> 4: twice as far from 2
    assert _times(keyed, "scaled-undone")["root"] == (0.0, 0.08, 0.12)
    assert key_times(section_of(projects.load(keyed / "grasp.project.json")).animation)["root"] == (0.0, 0.08, 0.16)


def test_a_tracks_interpolation_and_tension_are_edited(keyed: Path) -> None:
    def track(shot: str) -> Any:
        anim = section_of(projects.from_json(layout(keyed, shot)["project"])).animation
        assert anim is not None
        return anim.dofs[DOF]

    assert (track("tcb").interpolation, track("tcb").tension) == ("kochanek-bartels", 0.5)
    assert track("tcb-undone").interpolation == "kochanek-bartels" and track("tcb-undone").tension == 0.0
