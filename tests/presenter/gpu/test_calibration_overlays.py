"""The overlays with the display calibration on, in every output mode: the eye/frame tag is part of
the eye's picture, so it is corrected like the image (the formula of calibration_reference.py applied
to the uncalibrated read-back, to 1 code) and still decodes with protocol's tag decoder; the
photodiode patch and the frame-sequential sync mark drive sensors, so they stay exactly white or
black in their buffer-space corner, calibrated or not, warped eyes or not."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from presenter.gpu.calibration import EyeCalibration
from presenter.gpu.eye_slots import eye_slot
from presenter.gpu.overlays import OverlayState, PhotodiodePatch, SyncMark
from presenter.gpu.screen_regions import COMBINED_MODES, Rect, eye_regions, photodiode_rect, sync_rect
from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig
from presenter.service.readback import TagSample, read_tags
from tests.presenter.gpu.calibration_reference import CORRECTIONS, expected_buffers, shown, write_rig
from tests.presenter.gpu.eyes import decoded_tags, expected_tags, tagged_source

REGION = (320, 240)  # each eye's, the 160x120 tagged stimulus at twice its size
SIZES = {"side-by-side": (640, 240), "top-bottom": (320, 480)}
PATCH = PhotodiodePatch(corner="bottom-left", size_px=12)
MARK = SyncMark(kind="patch", size_px=8, corner="bottom-right")
ONSET = StereoPlan.of("tagged", 0, OverlayState(photodiode_white=True))


def _settings(tmp_path: Path, mode: str) -> CompositorSettings:
    """Every correction of the reference's "all" and its crosstalk, the tag, the patch, the mark."""
    rig = load_rig(write_rig(tmp_path, mode, SIZES.get(mode, REGION), CORRECTIONS["all"]))
    settings = CompositorSettings.from_rig(rig, texture_filter="nearest")
    return dataclasses.replace(settings, tag_overlay=True, photodiode=PATCH,
                               sync=MARK if mode == "frame-sequential" else None)  # fmt: skip


def _sensor_boxes(settings: CompositorSettings) -> dict[str, tuple[Rect, int]]:
    """The buffer-space squares and the code they must hold at an onset: the patch white in every
    buffer; in frame-sequential output the mark, white in 'left', black in 'right'."""
    boxes = {}
    for name in settings.surface_names:
        boxes[f"{name} photodiode"] = (photodiode_rect(settings.size_px, PATCH), 255)
        if settings.sync is not None:
            boxes[f"{name} sync"] = (sync_rect(settings.size_px, MARK), 255 if name == "left" else 0)
    return boxes


def _box(rect: Rect) -> tuple[slice, slice]:
    x, y, width, height = rect.pixels()
    return slice(y, y + height), slice(x, x + width)


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_the_tag_is_calibrated_like_the_picture_and_the_sensors_marks_are_not(
    gl_ctx: object, tmp_path: Path, mode: str
) -> None:
    settings = _settings(tmp_path, mode)
    # the same eyes uncalibrated, without the sensors' marks (the combined modes': their quad-buffer twin)
    plain = dataclasses.replace(settings, left_calibration=EyeCalibration(), right_calibration=EyeCalibration(),
                                photodiode=None, sync=None,
                                mode="quad-buffer" if mode in COMBINED_MODES else settings.mode)  # fmt: skip
    with OffscreenOutput(plain, ctx=gl_ctx) as output:
        output.preload(tagged_source(1))
        output.render(ONSET)
        buffers = output.read_all()
        pictures, tag_boxes = {}, {}
        for region in eye_regions(plain):
            x, y, w, h = region.rect.pixels()
            assert (w, h) == REGION
            pictures[region.display_eye] = buffers[region.surface][y : y + h, x : x + w] / 255.0
            tx, ty, tw, th = eye_slot(plain, region, ONSET, lambda _: 4 / 3).tag  # GL: y from the bottom
            top = plain.size_px[1] - ty - th - y
            tag_boxes[region.display_eye] = (slice(top, top + th), slice(tx - x, tx - x + tw))
        output.settings = settings
        output.render(ONSET)
        got = output.read_all()
    # the tag is corrected with the picture: its cells are no longer the uncalibrated black and white
    calibrated = shown(pictures, CORRECTIONS["all"], tmp_path, crosstalk=len(pictures) == 2)
    for eye, (rows, cols) in tag_boxes.items():
        cells = pictures[eye][rows, cols]
        assert {0.0, 1.0} <= set(np.unique(cells)), eye  # the tag's black and white cells
        assert np.abs(calibrated[eye][rows, cols] - cells).max() * 255.0 > 20, eye
    expected = expected_buffers(settings, calibrated)
    sensors = _sensor_boxes(settings)
    for name, image in got.items():
        compared = np.ones(image.shape[:2], bool)
        for what, (rect, code) in sensors.items():
            if what.startswith(f"{name} "):
                assert np.all(image[_box(rect)] == code), what  # uncorrected, in its corner
                compared[_box(rect)] = False
        error = np.abs(image.astype(float) - expected[name])[compared]
        assert error.max() <= 1, (name, float(error.max()))
    assert decoded_tags(settings, got) == expected_tags(settings, 0)


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["side-by-side", "dual-projector", "frame-sequential"])
def test_warped_calibrated_eyes_keep_decodable_tags_and_unwarped_sensor_marks(
    gl_ctx: object, tmp_path: Path, mode: str
) -> None:
    """Both eyes' geometry (a keystone, a mirrored one) with every correction and the crosstalk: the
    tags read back through each eye's unwarping (`presenter.service.readback`, as serve --verify-tags
    does), the patch and the mark stay where and what they are without a geometry."""
    settings = _settings(tmp_path, mode)
    left = ((40.0, 20.0), (300.0, 0.0), (310.0, 240.0), (10.0, 215.0))  # in each eye's 320x240 region
    right = ((15.0, 5.0), (315.0, 30.0), (305.0, 225.0), (5.0, 240.0))
    settings = dataclasses.replace(settings, left=EyeTransform(corners_px=left),
                                   right=EyeTransform(mirror_h=True, corners_px=right))  # fmt: skip
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(tagged_source(1))
        output.render(ONSET)
        got = output.read_all()
    readings = read_tags(TagSample(vsync=0, trial_id=1, frame=0, images=got, settings=settings))
    assert [(r.display_eye, r.tag_eye, r.tag_index, r.mirrored_h, r.ok) for r in readings] == [
        ("left", "left", 0, False, True), ("right", "right", 0, True, True)]  # fmt: skip
    for what, (rect, code) in _sensor_boxes(settings).items():
        assert np.all(got[what.split()[0]][_box(rect)] == code), what
