"""The operator's mirror window: where each buffer goes (pure), and, under Xvfb in a child process
(`mirror_probe`), that it shows exactly the subjects' buffers with the status line below them, and
that closing it leaves the output presenting."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from presenter.errors import OutputError
from presenter.output.mirror import BAND_PX, mirror_geometry
from tests.presenter.output.conftest import needs_display, run_python, write_rig


def test_without_a_size_the_buffers_sit_side_by_side_at_their_size_with_the_band_below() -> None:
    geometry = mirror_geometry((320, 240), 2)
    assert geometry.size_px == (640, 240 + BAND_PX)
    assert geometry.cells == ((0, 0, 320, 240), (320, 0, 320, 240))
    assert geometry.band == (0, 240, 640, BAND_PX)


def test_large_buffers_are_halved_until_they_fit() -> None:
    assert mirror_geometry((1920, 1080), 2).size_px == (960, 270 + BAND_PX)  # /4: 1920 wide halved fits 1280
    assert mirror_geometry((1920, 1080), 1).cells == ((0, 0, 960, 540),)
    assert mirror_geometry((1280, 720), 1).size_px == (640, 360 + BAND_PX)  # the band must fit too


def test_a_given_size_is_filled_keeping_the_aspect_centred_at_the_top() -> None:
    geometry = mirror_geometry((1920, 1080), 2, (800, 400))
    assert geometry.size_px == (800, 400)
    assert geometry.cells == ((0, 0, 400, 225), (400, 0, 400, 225))
    assert geometry.band == (0, 400 - BAND_PX, 800, BAND_PX)
    tall = mirror_geometry((100, 100), 1, (400, 124))
    assert tall.cells == ((150, 0, 100, 100),)


def test_a_size_with_no_room_above_the_band_is_refused() -> None:
    with pytest.raises(OutputError, match=rf"rig \[mirror\] size_px = \[640, {BAND_PX}\]: expected a height above"):
        mirror_geometry((320, 240), 1, (640, BAND_PX))


@pytest.fixture(scope="module")
def probed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    needs_display()
    folder = tmp_path_factory.mktemp("mirror-probe")
    window = {"kind": "window", "size_px": [320, 240]}
    rigs = {
        "emulated": write_rig(folder, "emulated", output={"mode": "quad-buffer", "quad_buffer": "emulated"},
                              display={"kind": "window", "size_px": [640, 240]}, mirror={"enabled": True}),
        "two-windows": write_rig(folder, "two-windows", output={"mode": "dual-projector"}, display=window,
                                 eyes={"right": {"mirror_h": True}}, mirror={"enabled": True}),
        "single": write_rig(folder, "single", output={"mode": "side-by-side"}, display=window,
                            overlays={"photodiode": {"enabled": True}}, mirror={"enabled": True}),
        "halved": write_rig(folder, "halved", output={"mode": "top-bottom"},
                            display={"kind": "window", "size_px": [1600, 800]}, mirror={"enabled": True}),
        "every-2": write_rig(folder, "every-2", output={"mode": "anaglyph"}, display=window,
                             mirror={"enabled": True, "every": 2}),
    }  # fmt: skip
    scenarios = [{"name": name, "rig": str(path), "frame": 2} for name, path in rigs.items()]
    done = run_python("-m", "tests.presenter.output.mirror_probe", str(folder), json.dumps(scenarios))
    assert done.returncode == 0, done.stderr
    return folder


def facts(folder: Path, name: str) -> dict[str, Any]:
    found: dict[str, Any] = json.loads((folder / f"{name}.json").read_text(encoding="utf-8"))
    return found


def image(folder: Path, name: str, part: str) -> np.ndarray:
    loaded: np.ndarray = np.load(folder / f"{name}-{part}.npy")
    return loaded


@pytest.mark.window
@pytest.mark.parametrize(("name", "surfaces"), [("emulated", 2), ("two-windows", 2), ("single", 1)])
def test_the_mirror_shows_every_buffer_pixel_for_pixel_with_the_line_below(
    probed: Path, name: str, surfaces: int
) -> None:
    found = facts(probed, name)
    assert len(found["cells"]) == surfaces == len(found["surfaces"])
    assert found["window_size_px"] == found["size_px"]  # an ordinary window of the mirror's size
    assert found["title"] in (None, f"probe {name} mirror")
    window, composed = image(probed, name, "mirror-window"), image(probed, name, "mirror")
    assert np.array_equal(window, composed)  # what the window holds is the composition, exactly
    for surface, (x, y, w, h) in zip(found["surfaces"], found["cells"], strict=True):
        subject = image(probed, name, surface)
        assert subject.shape == (h, w, 3)
        different = np.argwhere(np.any(composed[y : y + h, x : x + w] != subject, axis=-1))
        assert different.size == 0, (name, surface, len(different), different[:3].tolist())
    # The line is in the band below the buffers: with and without it, only the band differs.
    x, y, w, h = found["band"]
    empty = image(probed, name, "mirror-off")
    changed = np.any(composed != empty, axis=-1)
    assert not changed[:y].any() and changed[y : y + h].any()
    assert (composed[y : y + h] > 200).all(axis=-1).any()  # white text
    assert found["updates"] == [1, 2]  # each present updated it


@pytest.mark.window
def test_closing_the_mirror_leaves_the_output_presenting(probed: Path) -> None:
    for name in ("emulated", "two-windows", "single", "halved", "every-2"):
        assert facts(probed, name)["after_close"] == {
            "mirror": False, "should_close": False, "shows_status": False, "presented": True
        }, name  # fmt: skip


@pytest.mark.window
def test_large_buffers_are_shown_halved(probed: Path) -> None:
    found = facts(probed, "halved")
    assert found["size_px"] == [800, 400 + BAND_PX] and found["cells"] == [[0, 0, 800, 400]]
    subject, composed = image(probed, "halved", "screen"), image(probed, "halved", "mirror")
    assert subject.shape == (800, 1600, 3)
    # Nearest-pixel halving: every other pixel (which of each pair is the driver's choice).
    matches = max(
        float(np.mean(np.all(composed[:400] == subject[dy::2, dx::2], axis=-1))) for dy in (0, 1) for dx in (0, 1)
    )
    assert matches > 0.99, matches


@pytest.mark.window
def test_every_n_updates_the_mirror_every_n_th_present(probed: Path) -> None:
    assert facts(probed, "every-2")["updates"] == [1, 1]  # the first present updated it, the second did not
