"""The display calibration and the eyes' geometry together: a rig with a colour correction, crosstalk
and a keystone (corners_px) on each eye reads back, in the split layouts (the crosstalk's OTHER_EYE),
as OpenCV's warp of each eye's image followed by the documented formula with the other eye's WARPED
picture at the same place of its region; and calibrate-display's copy with both loads, while its
measurement rig switches every correction off."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.procedure import ColourRequest, GeometryRequest, colour_step, geometry_step
from presenter.calibration.readings import Patch, plan_patches
from presenter.calibration.screen import CalibrationScreen, measurement_rig
from presenter.gpu.calibration import EyeCalibration
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.output.offscreen import OffscreenOutput
from presenter.rig import load_rig
from tests.presenter.calibration.test_command import CHANNELS, DISPLAY, RIG
from tests.presenter.calibration.test_photo_geometry import MIRRORED, photo_of
from tests.presenter.gpu.calibration_reference import CORRECTIONS, OTHER, shown, write_rig
from tests.presenter.gpu.test_warp import LEFT_CORNERS, RIGHT_CORNERS, quad_mask, smooth_image

REGION = (160, 120)  # each eye's region in every mode below
SPLIT_SIZES = {"side-by-side": (320, 120), "top-bottom": (160, 240), "dual-projector": (160, 120)}
BACKGROUND = (0.2, 0.4, 0.6)
CORNERS = {"left": LEFT_CORNERS, "right": RIGHT_CORNERS}


def _warped(image: np.ndarray, corners: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, np.ndarray]:
    """The eye's picture in its region as values in [0, 1]: OpenCV's bilinear warp of `image` onto
    `corners` (pixel edges at whole numbers: OpenCV's centres are whole, hence the half pixel), the
    background outside; and the pixels at least 2 px from the quad's edges (inside or outside)."""
    height, width = image.shape[:2]
    source = np.float32([[0, 0], [width, 0], [width, height], [0, height]]) - 0.5
    matrix = cv2.getPerspectiveTransform(source, np.float32(corners) - 0.5)
    values = cv2.warpPerspective(image.astype(np.float32) / 255.0, matrix, REGION, flags=cv2.INTER_LINEAR,
                                 borderMode=cv2.BORDER_REPLICATE)  # fmt: skip
    quad = quad_mask(corners, REGION)
    kernel = np.ones((5, 5), np.uint8)
    away = cv2.erode(quad, kernel).astype(bool) | (cv2.dilate(quad, kernel) == 0)
    return np.where(quad[..., None].astype(bool), values, np.float32(BACKGROUND)).astype(float), away


def _rig(tmp_path: Path, mode: str) -> tuple[Path, dict[str, Any]]:
    """Every correction of the calibration reference's "all" on each eye, plus that eye's keystone."""
    eyes = {eye: {**table, "corners_px": [list(p) for p in CORNERS[eye]]} for eye, table in CORRECTIONS["all"].items()}
    path = write_rig(tmp_path, mode, SPLIT_SIZES[mode], eyes)
    text = path.read_text(encoding="utf-8")
    path.write_text(text.replace("[output]", f"[output]\nbackground_rgb = {list(BACKGROUND)}", 1), encoding="utf-8")
    return path, eyes


def _gentle(pictures: dict[str, np.ndarray], eyes: dict[str, Any], folder: Path) -> dict[str, np.ndarray]:
    """Per eye, the pixels where a code more in either eye's picture moves the code shown by at most
    1.5 codes. Bilinear sampling differs between OpenCV and the GPU by up to about half a code; close
    to black, where the cancellation leaves almost no light, the inverted transfer is nearly vertical
    and magnifies that into several codes, which is the sampling's difference, not the formula's."""
    base = shown(pictures, eyes, folder, crosstalk=True)
    slope = {eye: np.zeros_like(base[eye]) for eye in base}
    for moved in pictures:
        nudged = shown({**pictures, moved: pictures[moved] + 1.0 / 255.0}, eyes, folder, crosstalk=True)
        for eye in base:
            slope[eye] += np.abs(nudged[eye] - base[eye]) * 255.0
    return {eye: slope[eye].max(axis=-1) <= 1.5 for eye in base}


@pytest.mark.gl
@pytest.mark.parametrize("mode", list(SPLIT_SIZES))
def test_colour_and_crosstalk_are_applied_to_both_eyes_warped_pictures(
    gl_ctx: object, tmp_path: Path, mode: str
) -> None:
    path, eyes = _rig(tmp_path, mode)
    settings = CompositorSettings.from_rig(load_rig(path))
    images = {"left": smooth_image(1), "right": smooth_image(2)}
    with OffscreenOutput(settings, ctx=gl_ctx) as output:
        output.preload(ArraySource.from_rgb(images["left"][None], images["right"][None], stimulus_id="smooth",
                                            display_aspect=4 / 3))  # fmt: skip
        output.render(StereoPlan.of("smooth", 0))
        buffers = output.read_all()
    got = {}
    for region in eye_regions(settings):
        x, y, width, height = region.rect.pixels()
        assert (width, height) == REGION
        got[region.display_eye] = buffers[region.surface][y : y + height, x : x + width].astype(float)
    pictures, away = {}, np.ones(REGION[::-1], bool)
    for eye in ("left", "right"):
        pictures[eye], eye_away = _warped(images[eye], CORNERS[eye])
        away &= eye_away  # away from both eyes' edges: the crosstalk mixes them
    expected = {eye: np.round(codes * 255.0) for eye, codes in shown(pictures, eyes, tmp_path, crosstalk=True).items()}
    gentle = _gentle(pictures, eyes, tmp_path)
    for eye in ("left", "right"):
        compared = away & gentle[eye]
        assert compared.sum() > 0.9 * away.sum()  # all but the darkest few (2.7% of the right eye's)
        error = np.abs(got[eye] - expected[eye])[compared]
        assert error.max() <= 1, (mode, eye, float(error.max()))
    # the comparison tells the right sampling of the other eye from the wrong ones
    unwarped_other = {eye: {eye: pictures[eye], OTHER[eye]: _warped(images[OTHER[eye]], CORNERS[eye])[0]}
                      for eye in ("left", "right")}  # fmt: skip
    for eye in ("left", "right"):
        wrong = {
            "no crosstalk": shown(pictures, eyes, tmp_path, crosstalk=False)[eye],
            "the other eye through this eye's warp": shown(unwarped_other[eye], eyes, tmp_path, crosstalk=True)[eye],
        }
        for what, codes in wrong.items():
            assert np.abs(got[eye] - np.round(codes * 255.0))[away & gentle[eye]].max() > 2, (mode, eye, what)


def _calibrated_copy(tmp_path: Path) -> Path:
    """calibrate-display's workflow in-process: a measured response (lut) and crosstalk per eye, then
    the corners from photographs of the dot grid, written into the same copy of the rig."""
    rig = tmp_path / "lab.toml"
    rig.write_text(RIG)
    copy = tmp_path / "lab-calibrated.toml"
    readings = DISPLAY.read(plan_patches(levels=9, channels=CHANNELS), seed=0)
    colour_step(ColourRequest(rig=rig, output=copy, readings=readings, channels=CHANNELS, fit="lut"))
    grid = DotGrid(size_px=(512, 384))
    photos = {}
    for eye, homography in MIRRORED.items():
        photos[eye] = tmp_path / f"{eye}.png"
        cv2.imwrite(str(photos[eye]), photo_of(grid, homography @ np.diag([2.0, 2.0, 1.0]), seed=7))
    geometry_step(GeometryRequest(rig=copy, output=copy, photos=photos, grids={"left": grid, "right": grid},
                                  camera=None, aspect=512 / 384))  # fmt: skip
    return copy


@pytest.mark.gl
def test_a_calibrated_copy_loads_and_its_measurement_rig_switches_every_correction_off(
    gl_ctx: object, tmp_path: Path
) -> None:
    copy = _calibrated_copy(tmp_path)
    rig = load_rig(copy)
    for eye in ("left", "right"):
        config = getattr(rig.eyes, eye)
        assert config.colour is not None and config.colour.response == str(
            tmp_path / f"lab-calibrated-{eye}-response.csv"
        )
        assert config.corners_px is not None and any(config.crosstalk)
        assert config.mirror_h  # a rear projection, as the photographs show
    settings = CompositorSettings.from_rig(rig)
    assert settings.left_calibration != EyeCalibration() and settings.transform("left").corners_px is not None
    measured = measurement_rig(copy)
    for eye in ("left", "right"):
        config = getattr(measured.eyes, eye)
        assert (config.colour, config.crosstalk, config.crosstalk_floor, config.corners_px, config.mesh) == (
            None, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), None, None)  # fmt: skip
        assert not config.mirror_h
    with CalibrationScreen(measured, ctx=gl_ctx) as screen:  # what it shows: the patch's codes, texel for pixel
        patch = Patch(eye="left", channel="green", level=96 / 255, filter="left")
        screen.show_patch(patch)
        images = screen.read_back()
    assert images is not None
    assert np.all(images["left"] == np.array([round(v * 255) for v in patch.rgb], np.uint8))
    assert not images["right"].any()
