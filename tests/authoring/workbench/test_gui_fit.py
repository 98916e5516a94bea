"""The hand fit in the window, under Xvfb, on a 4-frame take: *Fit hand* without a plate is refused in
the status line; with one it runs in a worker and brings keys at the frames fitted and their
residuals into the project (the layout's project JSON), drawn as the residual strip; undo takes
them back and redo restores them; after the wrist is dragged at frame 1, *Re-fit neighbours* with
k = 1 re-fits frames 0..2 from that pose (frame 3 is left as it was), one undo step too; with the
keys at frames 0 and 3 selected, it re-fits around each (0..1 and 2..3), one undo step again. *Stop fit*
after the first frame fitted keeps that frame's keys and residual, as one undo step; closing the
window during a fit stops it and leaves the project as it was before the fit."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring import project as projects
from authoring.workbench.animation_section import key_times
from tests.authoring.tracking import handscene
from tests.authoring.workbench import handtake
from tests.authoring.workbench.scripted import launch, layout, section_at

pytestmark = pytest.mark.window

UNDO: list[dict[str, Any]] = [{"key": "z", "keys": ["left_ctrl"]}]
REDO: list[dict[str, Any]] = [{"key": "y", "keys": ["left_ctrl"]}]
CURVE_RGB = np.array([0.35, 0.85, 0.45]) * 255  # fitting.CURVE
UNSURE_RGB = np.array([1.0, 0.25, 0.25]) * 255  # fitting.UNSURE
WIDGETS = {
    "Fit hand",
    "Re-fit neighbours",
    "Stop fit",
    "plate",
    "fit from",
    "fit to",
    "k",
    "unsure px",
    "residual strip",
}


def _shot(name: str) -> dict[str, Any]:
    return {"screenshot": f"{name}.png"}


def _typed(field: str, text: str) -> list[dict[str, Any]]:
    return [{"click": field}, {"key": "a", "keys": ["left_ctrl"]}, {"text": text}, {"key": "enter"}]


@pytest.fixture(scope="module")
def fitted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("gui-fit")
    handtake.write(folder, frames=4)
    wrist = handscene.cameras()[0].project(handtake.truth(1).position_m)[0]
    steps = [
        {"frames": 2}, {"key": "f3"},
        {"click": "Fit hand"}, _shot("refused"),
        *_typed("plate", "plate"), {"click": "Fit hand"}, _shot("fitted"),
        *UNDO, _shot("undone"), *REDO, _shot("redone"),
        {"click": ">"}, {"drag_image": {"eye": "left", "from": wrist.tolist(), "to": (wrist + [3.0, 2.0]).tolist()}},
        *_typed("k", "1"), {"click": "Re-fit neighbours"}, _shot("refit"), *UNDO, _shot("refit-undone"),
        {"click": "key 0"}, {"click": "key 3", "keys": ["left_shift"]}, {"click": "Re-fit neighbours"},
        _shot("refit-keys"), *UNDO, _shot("refit-keys-undone"),
        *_typed("unsure px", "0.6"), _shot("unsure"),
        {"close": True},
    ]  # fmt: skip
    launch(folder, steps, [], "fit.project.json")
    return folder


def _frames(folder: Path, shot: str) -> set[int]:
    return {round(t * handtake.FPS) for ts in key_times(section_at(folder, shot).animation).values() for t in ts}


def _strip_pixels(folder: Path, shot: str, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where the residual strip of a screenshot has pixels of `rgb`: columns and rows from its corner."""
    x0, y0, x1, y1 = (round(v) for v in layout(folder, shot)["widgets"]["residual strip"])
    picture = cv2.cvtColor(cv2.imread(str(folder / "shots" / f"{shot}.png")), cv2.COLOR_BGR2RGB)[y0:y1, x0:x1]
    rows, columns = np.nonzero(np.abs(picture.astype(float) - rgb).max(axis=2) < 40)
    return columns, rows


def _curve_pixels(folder: Path, shot: str) -> int:
    return len(_strip_pixels(folder, shot, CURVE_RGB)[0])


def test_fit_hand_is_refused_without_a_plate_and_its_widgets_are_in_the_layout(fitted: Path) -> None:
    refused = layout(fitted, "refused")
    assert refused["status"].startswith("Fit hand: no plate:"), refused["status"]
    assert WIDGETS <= set(refused["widgets"]) and section_at(fitted, "refused").fit is None


def test_the_fit_brings_keys_and_residuals_drawn_on_the_timeline_and_undo_takes_them_back(fitted: Path) -> None:
    assert _frames(fitted, "undone") == {0} and section_at(fitted, "undone").fit is None
    record = section_at(fitted, "fitted").fit
    assert record is not None and record.plate == "plate" and sorted(record.residuals) == [0, 1, 2, 3]
    assert {0, 3} <= _frames(fitted, "fitted") and layout(fitted, "fitted")["status"] == "fitted frames 0..3"
    assert layout(fitted, "redone")["project"] == layout(fitted, "fitted")["project"]
    assert _curve_pixels(fitted, "fitted") > 20 and _curve_pixels(fitted, "undone") == 0


def test_refit_neighbours_refits_around_the_dragged_frame_as_one_undo_step(fitted: Path) -> None:
    refit = layout(fitted, "refit")
    assert refit["frame"] == 1 and refit["status"] == "re-fitted around frame 1: frames 0..2", refit["status"]
    assert refit["project"] != layout(fitted, "redone")["project"]
    record, before = section_at(fitted, "refit").fit, section_at(fitted, "redone").fit.residuals
    assert record is not None and sorted(record.residuals) == [0, 1, 2, 3] and record.residuals[3] == before[3]
    assert all(record.residuals[f] != before[f] for f in (0, 1, 2))
    assert layout(fitted, "refit-undone")["project"] == layout(fitted, "redone")["project"]


def test_refit_neighbours_with_keys_selected_refits_around_each_as_one_undo_step(fitted: Path) -> None:
    shot = layout(fitted, "refit-keys")
    assert shot["status"] == "re-fitted around frames 0, 3: frames 0..3", shot["status"]
    record = section_at(fitted, "refit-keys").fit
    assert record is not None and sorted(record.residuals) == [0, 1, 2, 3] and not record.failed
    assert shot["project"] != layout(fitted, "redone")["project"]
    assert layout(fitted, "refit-keys-undone")["project"] == layout(fitted, "redone")["project"]


def test_frames_over_the_unsure_level_are_marked_on_the_strip(fitted: Path) -> None:
    record = section_at(fitted, "unsure").fit
    assert record is not None and record.unsure_px == pytest.approx(0.6)
    unsure = record.unsure()
    assert unsure and unsure == tuple(f for f, r in sorted(record.residuals.items()) if r > 0.6)
    x0, _, x1, _ = layout(fitted, "unsure")["widgets"]["residual strip"]
    columns, _ = _strip_pixels(fitted, "unsure", UNSURE_RGB)
    marked = {round(c / (x1 - x0) * 3) for c in columns}  # the frames of the red bars (4 frames over the strip)
    assert marked == set(unsure) and len(_strip_pixels(fitted, "fitted", UNSURE_RGB)[0]) == 0
    saved = projects.to_json(projects.load(fitted / "fit.project.json"))  # what the window left on close
    assert saved == layout(fitted, "unsure")["project"]


@pytest.fixture(scope="module")
def stopped(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """A fit stopped by the button after its first frame, undone and redone; then a second fit that
    the window's closing stops (the child's stderr, with its status lines, comes back too)."""
    folder = tmp_path_factory.mktemp("gui-fit-stopped")
    handtake.write(folder, frames=4)
    steps = [
        {"frames": 2}, {"key": "f3"}, _shot("before"), *_typed("plate", "plate"),
        {"click": "Fit hand"}, {"click": "Stop fit", "after_fits": 1}, _shot("stopped"),
        *UNDO, _shot("stop-undone"), *REDO, _shot("stop-redone"),
        {"click": "Fit hand"}, {"close": True, "after_fits": 1},
    ]  # fmt: skip
    return folder, launch(folder, steps, [], "fit.project.json", log_info=True)


def test_stop_fit_keeps_the_frames_fitted_so_far_as_one_undo_step(stopped: tuple[Path, str]) -> None:
    folder, _ = stopped
    shot = layout(folder, "stopped")
    assert shot["status"] == "fitted frames 0..0 (stopped)", shot["status"]
    record = section_at(folder, "stopped").fit
    assert record is not None and list(record.residuals) == [0] and not record.failed
    assert _frames(folder, "stopped") == {0} and shot["project"] != layout(folder, "before")["project"]
    assert layout(folder, "stop-undone")["project"] == layout(folder, "before")["project"]
    assert layout(folder, "stop-redone")["project"] == shot["project"]


def test_closing_the_window_during_a_fit_stops_it_and_keeps_the_project_as_before_it(stopped: tuple[Path, str]) -> None:
    folder, stderr = stopped
    saved = projects.to_json(projects.load(folder / "fit.project.json"))
    assert saved == layout(folder, "stop-redone")["project"]
    assert "closing: the fit stops at its next frame boundary" in stderr and "still runs after 60 s" not in stderr
