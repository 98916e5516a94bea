"""`presenter preview` under Xvfb, in a child process driven by a key script: the window opens, renders,
the keys act, and every screenshot equals, pixel for pixel, the offscreen render of the same frame and settings."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from presenter.gpu.overlays import OverlayState, fixation_spot
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.decode import open_stimulus
from presenter.media.spec import spec_from_manifest
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig, with_mode
from tests.presenter.gpu.eyes import decoded_tags, expected_tags
from tests.presenter.output.conftest import Stimulus, needs_display, png, presenter, without_display, write_rig

# Paused from the first refresh: quad-buffer (two buffers side by side), eyes swapped, two frames on,
# two modes on (side-by-side), resized, fullscreen and back, playing again; q quits before the last shot.
SCRIPT = "space,shot,e,shot,right,right,shot,m,m,shot,resize:500x300,shot,f,shot,f,shot,space,tick,tick,tick,tick,shot,q,shot"


@dataclasses.dataclass(frozen=True)
class Run:
    rig: Path
    folder: Path
    shots: list[dict[str, Any]]
    stderr: str


@pytest.fixture(scope="module")
def scripted(tagged_stimulus: Stimulus, tmp_path_factory: pytest.TempPathFactory) -> Run:
    needs_display()
    folder = tmp_path_factory.mktemp("preview")
    rig = write_rig(
        folder, "preview-test",
        output={"mode": "side-by-side", "background_rgb": [0.2, 0.2, 0.2]},
        display={"kind": "window", "size_px": [640, 240]},
        overlays={"fixation": {"visible": True, "radius": 0.03}, "photodiode": {"enabled": True, "size_px": 12}},
        clock={"kind": "swap"},
    )  # fmt: skip
    done = presenter("preview", str(tagged_stimulus.manifest), "--rig", str(rig), "--mode", "quad-buffer",
                     "--script", SCRIPT, "--screenshot-dir", str(folder / "shots"))  # fmt: skip
    assert done.returncode == 0, done.stderr
    shots = json.loads((folder / "shots" / "shots.json").read_text(encoding="utf-8"))
    assert done.stdout.split() == [str(folder / "shots" / shot["file"]) for shot in shots]
    return Run(rig=rig, folder=folder / "shots", shots=shots, stderr=done.stderr)


pytestmark = pytest.mark.window


def test_the_keys_act_on_what_the_window_shows(scripted: Run) -> None:
    shots = scripted.shots
    assert len(shots) == 8  # q quit before the last shot
    modes = [s["mode"] for s in shots]
    assert modes == ["quad-buffer"] * 3 + ["side-by-side"] * 5  # --mode, then m twice (via dual-projector)
    assert [s["swap_eyes"] for s in shots] == [False] + [True] * 7  # e
    assert [s["playing"] for s in shots] == [False] * 7 + [True]  # space pauses, space plays
    frames = [s["frame"] for s in shots]
    assert frames[1] == frames[0] and frames[2] == (frames[0] + 2) % 6 and frames[2:7] == [frames[2]] * 5
    # A paused frame is shown as a one-frame trial, then held: white patch at its onset, black when held
    # (two refreshes later at the latest: 25 fps at 60 Hz holds a frame 2 or 3 refreshes).
    assert (shots[0]["photodiode"], shots[2]["photodiode"]) == (True, True)
    assert [s["photodiode"] for s in shots[4:7]] == [False] * 3
    assert shots[7]["vsync"] >= shots[6]["vsync"] + 5  # playing again, on later vsyncs
    assert shots[0]["surfaces"] == {"left": [0, 0, 320, 240], "right": [320, 0, 320, 240]}
    assert shots[0]["buffer_size_px"] == [320, 240] and shots[3]["buffer_size_px"] == [640, 240]
    assert [s["window_size_px"] for s in (shots[4], shots[6])] == [[500, 300]] * 2  # resize: the buffer follows
    assert shots[4]["buffer_size_px"] == [500, 300]
    assert [s["fullscreen"] for s in shots[4:7]] == [False, True, False]  # f, f
    assert shots[5]["window_size_px"] == shots[5]["buffer_size_px"] and shots[5]["window_size_px"][0] > 640


def test_no_vsync_under_xvfb_is_said_and_the_preview_paces_itself(scripted: Run) -> None:
    assert "clock: paced instead of swap: no vsync: swaps return at once" in scripted.stderr


@pytest.mark.gl
def test_each_screenshot_shows_the_right_eyes_and_equals_the_offscreen_render(
    scripted: Run, tagged_stimulus: Stimulus, gl_ctx: object
) -> None:
    rig = load_rig(scripted.rig)
    fixation = fixation_spot(rig.overlays.fixation)
    first = CompositorSettings.from_rig(rig, size_px=(640, 240))
    with OffscreenOutput(first, ctx=gl_ctx) as offscreen:
        decoder = open_stimulus(spec_from_manifest(tagged_stimulus.manifest))
        offscreen.preload(decoder)
        for shot in scripted.shots:
            screenshot = png(scripted.folder / shot["file"])
            width, height = shot["window_size_px"]
            assert screenshot.shape == (height, width, 3)
            size = (shot["buffer_size_px"][0], shot["buffer_size_px"][1])
            settings = dataclasses.replace(
                CompositorSettings.from_rig(with_mode(rig, shot["mode"]), size_px=size), swap_eyes=shot["swap_eyes"]
            )
            offscreen.settings = settings
            overlays = OverlayState(fixation=fixation, photodiode_white=shot["photodiode"])
            offscreen.render(StereoPlan.of("pattern", shot["frame"], overlays))
            surfaces = {}
            for name, (x, y, w, h) in shot["surfaces"].items():
                surfaces[name] = screenshot[y : y + h, x : x + w]
                reference = offscreen.read(name)  # the same driver: the very same pixels
                different = np.argwhere(np.any(surfaces[name] != reference, axis=-1))
                assert different.size == 0, (shot["file"], name, len(different), different[:3].tolist())
            assert decoded_tags(settings, surfaces) == expected_tags(settings, shot["frame"]), shot["file"]


@pytest.mark.parametrize(
    ("args", "env", "status", "message"),
    [
        (["--script", "shot"], None, 1,
         "presenter preview: --script has shot tokens: expected --screenshot-dir DIR for the screenshots"),
        (["--script", "space,jump"], None, 1, "argument --script: preview script token 'jump': expected a key"),
        (["--frames", "1"], "no-display", 1,
         "presenter preview: no X display to open windows or list monitors on: the DISPLAY environment variable is not set"),
    ],
)  # fmt: skip
def test_refusals_are_one_line(
    tagged_stimulus: Stimulus, args: list[str], env: str | None, status: int, message: str
) -> None:
    done = presenter("preview", str(tagged_stimulus.manifest), *args, env=without_display() if env else None)
    assert done.returncode == status
    assert message in done.stderr.strip() and done.stderr.strip().count("\n") == 0, done.stderr


def test_the_default_rig_plays_and_quits_after_the_frames_asked(tagged_stimulus: Stimulus) -> None:
    needs_display()
    done = presenter("preview", str(tagged_stimulus.manifest), "--frames", "3")
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""
