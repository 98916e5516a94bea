"""Opening a movie, a model and a calibration object from the window's own file browser (under Xvfb).

`portable_file_dialogs` needs zenity or kdialog, which a headless machine lacks: the window lists
folders itself. The session browses into a folder, opens another stimulus's manifest as the source
movie (the views then show it: a red 160x120 take), a model exported by `authoring model export`,
and a second calibration object; the movie and the model are undone and redone.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring import project as projects
from authoring.export import Encoding, write_stimulus
from authoring.workbench.animation_section import section_of
from authoring.workbench.browser import list_folder
from tests.authoring.workbench.scripted import cli_project, launch, layout, run_command
from tests.authoring.workbench.synthetic import STIMULUS_ID

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}
UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]
LEFT_VIEW = (slice(120, 300), slice(40, 330))


@pytest.fixture(scope="module")
def browsed(take: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("files")
    cli_project(folder, take, [], POSE)
    red = [np.full((120, 160, 3), (220, 30, 30), dtype=np.uint8) for _ in range(4)]
    write_stimulus(folder / "other", "small", red, red, fps=Fraction(25), encoding=Encoding(codec="ffv1"),
                   catalog=folder / "other")  # fmt: skip
    run_command("model", "export", "hand-left", str(folder / "left.glb"))
    points = [{"name": f"Q{i + 1}", "xyz": [0.01 * i, 0.02 * (i % 3), 0.03 * (i % 2)]} for i in range(7)]
    (folder / "OBJECT2.json").write_text(json.dumps({"points": points}))
    steps = [
        {"frames": 2},
        {"click": "Open movie"}, {"click": "folder other"}, {"click": "file small.stim.toml"}, {"click": "Open file"},
        {"frames": 2}, {"screenshot": "movie.png"}, *UNDO, {"frames": 2}, {"screenshot": "movie-undone.png"}, *REDO,
        {"frames": 2},
        {"click": "Open model"}, {"click": "file left.glb"}, {"click": "Open file"}, {"screenshot": "model.png"},
        *UNDO, {"screenshot": "model-undone.png"}, *REDO,
        {"click": "Open object"}, {"click": "file OBJECT2.json"}, {"click": "Open file"}, {"screenshot": "object.png"},
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, ["--object", "OBJECT.json"], "grasp.project.json")
    return folder


def _project(folder: Path, shot: str) -> projects.Project:
    return projects.from_json(layout(folder, shot)["project"])


def test_a_movie_opened_in_the_browser_becomes_the_source_and_is_shown(browsed: Path) -> None:
    opened, undone = _project(browsed, "movie"), _project(browsed, "movie-undone")
    assert opened.source is not None and opened.source.movie == "other/small.stim.toml"
    assert (opened.source.frame_count, opened.source.image_size) == (4, (160, 120))
    assert undone.source is not None and undone.source.movie == STIMULUS_ID  # the catalog take again
    final = projects.load(browsed / "grasp.project.json")
    assert final.source == opened.source
    shown, before = (cv2.imread(str(browsed / "shots" / f"{s}.png"))[LEFT_VIEW] for s in ("movie", "movie-undone"))
    red = (shown[..., 2] > 180) & (shown[..., 1] < 80)  # BGR: the red take fills the view
    assert red.mean() > 0.5 and ((before[..., 2] > 180) & (before[..., 1] < 80)).mean() < 0.01


def test_a_model_and_an_object_open_from_the_browser(browsed: Path) -> None:
    assert section_of(_project(browsed, "model")).model == "left.glb"
    assert section_of(_project(browsed, "model-undone")).model == "hand-right"  # as the imported animation said
    assert section_of(projects.load(browsed / "grasp.project.json")).model == "left.glb"
    widgets = layout(browsed, "object")["widgets"]
    assert {f"point Q{i}" for i in range(1, 8)} <= set(widgets) and "point P1" not in widgets


def test_the_listing_shows_folders_and_the_files_of_the_kind(browsed: Path) -> None:
    listing = list_folder(browsed, "object")
    assert {"other", "stimuli", "shots"} <= set(listing.folders)
    assert "OBJECT2.json" in listing.files and "left.glb" not in listing.files
    assert "left.glb" in list_folder(browsed, "model").files
    assert list_folder(browsed / "missing", "movie").error is not None
