"""`presenter preview` under Xvfb, in a child process driven by a key script: the window opens, renders,
the keys act, and every screenshot equals, pixel for pixel, the offscreen render of the same frame and settings."""

from __future__ import annotations

import dataclasses
import json
import re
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
from presenter.output.status_line import box_height
from presenter.rig import load_rig, with_mode
from tests.presenter.gpu.eyes import decoded_tags, expected_tags
from tests.presenter.output.conftest import Stimulus, needs_display, png, presenter, without_display, write_rig

# The text over the window hidden (i), paused from the first refresh: quad-buffer (two buffers side by
# side), eyes swapped, two frames on, two modes on (side-by-side), resized, fullscreen and back, playing
# again; q quits before the last shot.
SCRIPT = "i,space,shot,e,shot,right,right,shot,m,m,shot,resize:500x300,shot,f,shot,f,shot,space,tick,tick,tick,tick,shot,q,shot"


@dataclasses.dataclass(frozen=True)
class Run:
    rig: Path
    folder: Path
    shots: list[dict[str, Any]]
    stderr: str
    stdout: list[str]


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
    printed = done.stdout.splitlines()
    assert [line for line in printed if not line.startswith("key ")] == [
        str(folder / "shots" / shot["file"]) for shot in shots
    ]
    return Run(rig=rig, folder=folder / "shots", shots=shots, stderr=done.stderr, stdout=printed)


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


def test_every_key_press_is_printed_with_what_it_did(scripted: Run) -> None:
    keys = [line for line in scripted.stdout if line.startswith("key ")]
    assert keys[:4] == [
        "key i: hide / show the status line -> status line hidden",
        "key space: play / pause -> paused at frame 0",
        "key e: swap eyes -> eyes swapped",
        "key right: step a frame on (paused) -> paused at frame 1",
    ]
    assert "key m: next output mode -> mode dual-projector" in keys and keys[-1] == "key q: quit -> quitting"
    assert "key f: fullscreen / windowed -> fullscreen" in keys and "key space: play / pause -> playing" in keys


def test_the_title_follows_the_status_line(scripted: Run) -> None:
    shots = scripted.shots

    def steady(text: str) -> str:  # the missed count may lag: counters are throttled
        return re.sub(r"missed \d+", "missed N", text)

    assert all(steady(shot["title"]) == steady(f"mirrorstim preview: {shot['status_line']}") for shot in shots[:7])
    assert re.fullmatch(
        r"pattern  frame 0/6  paused  mode quad-buffer  eyes as stored  missed \d+", shots[0]["status_line"]
    )
    assert "mode side-by-side  eyes swapped" in shots[3]["title"]
    assert all(shot["text_boxes"] == [] for shot in shots)  # i hid the text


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
        (["--refreshes", "1"], "no-display", 1,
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
    done = presenter("preview", str(tagged_stimulus.manifest), "--refreshes", "3")
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""


# The text over the window: labels and the line (at start), none (i), all and the keys (i, h), a single-buffer
# mode with its line (m twice: h hidden by the next key), and without (i).
TEXT_SCRIPT = "space,shot,i,shot,i,h,shot,m,m,shot,i,shot"


@pytest.fixture(scope="module")
def texts(tagged_stimulus: Stimulus, tmp_path_factory: pytest.TempPathFactory) -> Run:
    needs_display()
    folder = tmp_path_factory.mktemp("preview-text")
    rig = write_rig(folder, "preview-text", output={"mode": "quad-buffer", "quad_buffer": "emulated"},
                    display={"kind": "window", "size_px": [640, 240]}, clock={"kind": "paced"})  # fmt: skip
    done = presenter("preview", str(tagged_stimulus.manifest), "--rig", str(rig), "--script", TEXT_SCRIPT,
                     "--screenshot-dir", str(folder / "shots"))  # fmt: skip
    assert done.returncode == 0, done.stderr
    shots = json.loads((folder / "shots" / "shots.json").read_text(encoding="utf-8"))
    return Run(rig=rig, folder=folder / "shots", shots=shots, stderr=done.stderr, stdout=done.stdout.splitlines())


def text_mask(shot: dict[str, Any], shape: tuple[int, ...]) -> np.ndarray:
    mask = np.zeros(shape[:2], dtype=bool)
    for _, x, y, w, h in shot["text_boxes"]:
        mask[y : y + h, x : x + w] = True
    return mask


def test_the_text_is_drawn_over_the_window_and_nothing_else_changes(texts: Run) -> None:
    shots = texts.shots
    images = [png(texts.folder / shot["file"]) for shot in shots]
    assert {shot["frame"] for shot in shots} == {0}  # paused throughout
    labels = [[box[0] for box in shot["text_boxes"]] for shot in shots]
    line = shots[0]["status_line"]
    assert labels[0] == ["LEFT buffer (quad-buffer)", "RIGHT buffer (quad-buffer)", line]
    assert labels[1] == [] and labels[4] == []
    assert labels[2] == ["LEFT buffer (quad-buffer)", "RIGHT buffer (quad-buffer)", "space        play / pause",
                         shots[2]["status_line"]]  # fmt: skip
    assert labels[3] == [shots[3]["status_line"]] and "mode side-by-side" in shots[3]["status_line"]
    band = shots[0]["text_boxes"][2]
    assert band[1:] == [0, 240 - box_height(1), 640, box_height(1)]  # along the bottom, the window's width
    # With the text and without: the pixels differ inside the text's boxes, and nowhere else.
    for with_text, without in ((0, 1), (2, 1), (3, 4)):
        mask = text_mask(shots[with_text], images[with_text].shape)
        changed = np.any(images[with_text] != images[without], axis=-1)
        assert changed[mask].mean() > 0.5, (with_text, changed[mask].mean())  # the box darkens what is under it
        assert not changed[~mask].any(), (with_text, np.argwhere(changed & ~mask)[:3].tolist())
    assert (images[0][mask := text_mask(shots[0], images[0].shape)] > 200).all(axis=-1).any()  # white text
    assert mask.any()
    keys = [line for line in texts.stdout if line.startswith("  ")]
    assert keys and keys[0].split(None, 1) == ["space", "play / pause"]  # h printed the keys too
