"""`presenter preview`'s corner keys under Xvfb: c selects a corner, w a s d / W A S D move it, shown at
once (each screenshot equals the offscreen render of the corners then), and k writes them into the
rig file, which keeps its other lines and loads back to the corners shown."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.gpu.overlays import OverlayState
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.decode import open_stimulus
from presenter.media.spec import spec_from_manifest
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig
from tests.presenter.output.conftest import Stimulus, needs_display, png, presenter

pytestmark = pytest.mark.window

RIG = """schema_version = 1
description = "corner keys"   # kept

[output]
mode = "side-by-side"
background_rgb = [0.2, 0.2, 0.2]

[display]
kind = "window"
size_px = [640, 240]

[eyes.right]
mirror_h = true   # rear projection: kept
scale = 0.5       # the corners replace it

[clock]
kind = "paced"
"""
# hide the text, pause; left top-left 21 px right and 1 down; then the right eye's top-right (five c on)
# 10 px left (the right eye is mirrored and scaled 0.5: its picture starts at [80, 60]-[240, 180]); keep.
SCRIPT = "i,space,c,D,D,d,s,shot,c,c,c,c,c,A,shot,k,tick"
LEFT = ((21.0, 1.0), (320.0, 0.0), (320.0, 240.0), (0.0, 240.0))
RIGHT = ((80.0, 60.0), (230.0, 60.0), (240.0, 180.0), (80.0, 180.0))


@pytest.mark.gl
def test_corner_keys_move_the_image_live_and_k_writes_them_into_the_rig(
    tagged_stimulus: Stimulus, tmp_path: Path, gl_ctx: object
) -> None:
    needs_display()
    rig_path = tmp_path / "lab.toml"
    rig_path.write_text(RIG, encoding="utf-8")
    done = presenter("preview", str(tagged_stimulus.manifest), "--rig", str(rig_path), "--script", SCRIPT,
                     "--screenshot-dir", str(tmp_path / "shots"))  # fmt: skip
    assert done.returncode == 0, done.stderr
    keys = [line for line in done.stdout.splitlines() if line.startswith("key ")]
    assert keys[2].endswith("-> left eye top-left corner at [0, 0]") and keys[2].startswith("key c: select")
    assert keys[3].startswith("key D: move that corner") and keys[3].endswith("-> left eye top-left corner at [10, 0]")
    assert keys[6].endswith("-> left eye top-left corner at [21, 1]")
    assert keys[11].endswith("-> right eye top-right corner at [240, 60]")
    assert keys[12].endswith("-> right eye top-right corner at [230, 60]")
    assert keys[13].startswith(
        f"key k: keep the corners moved: write them into the rig file -> written into '{rig_path}'"
    )

    text = rig_path.read_text(encoding="utf-8")
    assert "# kept" in text and "mirror_h = true   # rear projection: kept" in text and "scale" not in text
    written = tomllib.loads(text)["eyes"]
    assert written["left"]["corners_px"] == [list(p) for p in LEFT] and written["right"]["corners_px"] == [
        list(p) for p in RIGHT
    ]

    rig = load_rig(rig_path)  # the file written is a rig, with the corners shown
    shots = json.loads((tmp_path / "shots" / "shots.json").read_text(encoding="utf-8"))
    final = CompositorSettings.from_rig(rig)
    first = dataclasses.replace(final, right=EyeTransform(mirror_h=True, scale=0.5))  # before the right eye moved
    with OffscreenOutput(final, ctx=gl_ctx) as offscreen:
        offscreen.preload(open_stimulus(spec_from_manifest(tagged_stimulus.manifest)))
        for shot, settings in zip(shots, (first, final), strict=True):
            offscreen.settings = settings
            offscreen.render(StereoPlan.of("pattern", shot["frame"], OverlayState(photodiode_white=shot["photodiode"])))
            x, y, w, h = shot["surfaces"]["screen"]
            screenshot = png(tmp_path / "shots" / shot["file"])[y : y + h, x : x + w]
            # the window's GL and the offscreen context round the warp's division differently: a code or
            # two where the pattern's black and white cells meet (Y, U and V each), and pixels whose centre
            # an edge goes through may fall either side
            difference = np.abs(screenshot.astype(int) - offscreen.read("screen").astype(int)).max(axis=-1)
            near_edges = _edges(settings)
            assert difference[~near_edges].max() <= 3 and np.mean(difference[~near_edges] > 0) < 0.01, shot["file"]
        offscreen.settings = dataclasses.replace(
            final, left=EyeTransform(), right=EyeTransform(mirror_h=True, scale=0.5)
        )
        offscreen.render(StereoPlan.of("pattern", shots[0]["frame"]))
        unmoved = np.abs(screenshot.astype(int) - offscreen.read("screen").astype(int)).max(axis=-1)
        assert unmoved[~_edges(final)].max() > 100  # the corners did move the images


def _edges(settings: CompositorSettings) -> np.ndarray:
    """The pixels within 1.5 px of an eye's warped image's edges (side-by-side: the right eye from x = 320)."""
    mask = np.zeros((240, 640), np.uint8)
    for transform, left in ((settings.left, 0.0), (settings.right, 320.0)):
        if transform.corners_px is not None:
            points = np.int32(np.round((np.float32(transform.corners_px) + (left - 0.5, -0.5)) * 16))
            cv2.polylines(mask, [points], isClosed=True, color=1, thickness=3, shift=4)
    return mask.astype(bool)
