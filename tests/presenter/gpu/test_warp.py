"""Per-eye geometry (corners_px, mesh) read back in every mode that has a region per eye and compared
with OpenCV's warpPerspective of the same image; identity corners bit for bit as without them; a
mesh that samples a homography matches it; the tag and fixation spot move with the image."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np
import pytest

from presenter.gpu.overlays import FixationSpot, OverlayState, PhotodiodePatch
from presenter.gpu.screen_regions import eye_regions, image_rect, mirror_rect
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ArraySource
from presenter.output.offscreen import OffscreenOutput
from presenter.rig.geometry import Mesh
from presenter.service.readback import TagSample, read_tags
from tests.presenter.gpu.eyes import decoded_tags, expected_tags, tagged_source

EYE = (96, 72)  # each eye's image, 4:3
BACKGROUND = (0.2, 0.4, 0.6)
BACKGROUND_CODES = (51, 102, 153)
# the split modes and their buffer sizes: each eye's region 160x120 (the image letterboxed into 160x120)
SPLIT = {
    "side-by-side": (320, 120), "top-bottom": (160, 240), "quad-buffer": (160, 120),
    "frame-sequential": (160, 120), "dual-projector": (160, 120), "mono-left": (160, 120),
    "mono-right": (160, 120), "spanning dual-projector": (320, 120),
}  # fmt: skip
LEFT_CORNERS = ((12.5, 8.0), (150.0, 3.0), (141.0, 115.0), (4.0, 104.5))
RIGHT_CORNERS = ((30.0, 20.0), (130.0, 10.0), (150.0, 110.0), (10.0, 90.0))


def smooth_image(seed: int) -> np.ndarray:
    """A smooth random RGB image (bilinear sampling differences stay well under a code inside it)."""
    rng = np.random.default_rng(seed)
    coarse = rng.integers(0, 256, (7, 9, 3)).astype(np.float32)
    return np.clip(cv2.resize(coarse, EYE, interpolation=cv2.INTER_CUBIC), 0, 255).astype(np.uint8)


@pytest.fixture
def output(gl_ctx: object) -> Iterator[OffscreenOutput]:
    settings = CompositorSettings(size_px=(160, 120), background_rgb=BACKGROUND)
    with OffscreenOutput(settings, ctx=gl_ctx) as out:
        left, right = smooth_image(1), smooth_image(2)
        out.preload(ArraySource.from_rgb(left[None], right[None], stimulus_id="smooth", display_aspect=4 / 3))
        out.preload(tagged_source(1, width=160, height=120, stimulus_id="tagged"))
        yield out


def _reference(
    image: np.ndarray, corners: tuple[tuple[float, float], ...], size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """OpenCV's warp of `image` onto `corners` (pixel edges at whole numbers, as the rig says; OpenCV's
    pixel centres are whole, hence the half pixel), and the pixels at least 2 px inside the quad."""
    height, width = image.shape[:2]
    source = np.float32([[0, 0], [width, 0], [width, height], [0, height]]) - 0.5
    matrix = cv2.getPerspectiveTransform(source, np.float32(corners) - 0.5)
    warped = cv2.warpPerspective(image, matrix, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return warped.astype(int), cv2.erode(quad_mask(corners, size), np.ones((5, 5), np.uint8)).astype(bool)


def quad_mask(corners: tuple[tuple[float, float], ...], size: tuple[int, int]) -> np.ndarray:
    """1 on the pixels whose centre is inside the quad (OpenCV's rasteriser, 1/16 px corners)."""
    points = np.int32(np.round((np.float32(corners) - 0.5) * 16))
    return cv2.fillConvexPoly(np.zeros(size[::-1], np.uint8), points, 1, shift=4)


def _regions(settings: CompositorSettings, images: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each displayed eye's region cut out of the read-back buffers."""
    cut = {}
    for region in eye_regions(settings):
        x, y, width, height = region.rect.pixels()
        cut[region.display_eye] = images[region.surface][y : y + height, x : x + width]
    return cut


def _split(mode: str, **keys: Any) -> CompositorSettings:
    """The settings of a SPLIT mode (its buffer size, the spanning layout where it says so)."""
    layout = "spanning" if mode.startswith("spanning") else "two-buffers"
    return CompositorSettings(mode=mode.split()[-1], size_px=SPLIT[mode], dual_projector=layout,  # type: ignore[arg-type]
                              background_rgb=BACKGROUND, **keys)  # fmt: skip


@pytest.mark.gl
@pytest.mark.parametrize("mode", list(SPLIT))
@pytest.mark.parametrize("swap_eyes", [False, True])
def test_corners_match_opencv_in_every_split_mode(output: OffscreenOutput, mode: str, swap_eyes: bool) -> None:
    settings = _split(mode, swap_eyes=swap_eyes, left=EyeTransform(corners_px=LEFT_CORNERS),
                      right=EyeTransform(corners_px=RIGHT_CORNERS))  # fmt: skip
    output.settings = settings
    output.render(StereoPlan.of("smooth", 0))
    shown = _regions(settings, output.read_all())
    for eye, got in shown.items():
        stimulus_eye = {"left": "right", "right": "left"}[eye] if swap_eyes else eye
        image = smooth_image(1 if stimulus_eye == "left" else 2)
        corners = LEFT_CORNERS if eye == "left" else RIGHT_CORNERS
        expected, inside = _reference(image, corners, (160, 120))
        assert np.abs(got.astype(int)[inside] - expected[inside]).max() <= 1, (mode, eye)
        outside = cv2.dilate(quad_mask(corners, (160, 120)), np.ones((5, 5), np.uint8)) == 0
        assert np.all(got[outside] == BACKGROUND_CODES), (mode, eye)


def _identity_corners(settings: CompositorSettings, eye: str) -> tuple[tuple[float, float], ...]:
    """The corners of the rectangle the eye's image is drawn in without a geometry (region pixels)."""
    mono = dataclasses.replace(settings, mode="quad-buffer")  # mono: the shown eye's region is the whole buffer too
    region = next(r for r in eye_regions(settings if settings.mode[:4] != "mono" else mono) if r.display_eye == eye)
    transform = settings.transform(eye)
    x, y, width, height = mirror_rect(image_rect(region.rect, 4 / 3, transform), region.rect, transform).pixels()
    rx, ry, _, _ = region.rect.pixels()
    x, y = x - rx, y - ry
    return ((x, y), (x + width, y), (x + width, y + height), (x, y + height))


@pytest.mark.gl
@pytest.mark.parametrize("mode", list(SPLIT))
def test_identity_corners_draw_exactly_what_no_geometry_draws(output: OffscreenOutput, mode: str) -> None:
    plain = _split(mode, left=EyeTransform(mirror_h=True), right=EyeTransform(mirror_v=True),
                   photodiode=PhotodiodePatch(corner="top-left", size_px=8), tag_overlay=True)  # fmt: skip
    warped = dataclasses.replace(
        plain,
        left=EyeTransform(mirror_h=True, corners_px=_identity_corners(plain, "left")),
        right=EyeTransform(mirror_v=True, corners_px=_identity_corners(plain, "right")),
    )
    spot = OverlayState(fixation=FixationSpot(x=0.3, y=-0.2, radius=0.05, luminance=1.0))
    for stimulus_id in ("smooth", "tagged"):
        drawn = []
        for settings in (plain, warped):
            output.settings = settings
            output.render(StereoPlan.of(stimulus_id, 0, overlays=spot))
            drawn.append(output.read_all())
        for surface, image in drawn[0].items():
            assert np.array_equal(image, drawn[1][surface]), (mode, stimulus_id, surface)
    assert decoded_tags(warped, drawn[1]) == expected_tags(warped, 0)


def _mesh_of(corners: tuple[tuple[float, float], ...], rows: int, cols: int, interpolation: str) -> Mesh:
    """A mesh whose nodes sample the homography onto `corners` (computed here, with OpenCV)."""
    square = np.float32([[0, 0], [1, 0], [1, 1], [0, 1]])
    matrix = cv2.getPerspectiveTransform(square, np.float32(corners)).astype(float)
    u, v = np.meshgrid(np.linspace(0, 1, cols), np.linspace(0, 1, rows))
    nodes = cv2.perspectiveTransform(np.stack([u, v], axis=-1).reshape(1, -1, 2), matrix)[0]
    points = tuple((float(x), float(y)) for x, y in nodes)
    return Mesh(source="test", rows=rows, cols=cols, interpolation=interpolation, points_px=points)  # type: ignore[arg-type]


@pytest.mark.gl
@pytest.mark.parametrize(("interpolation", "nodes"), [("bilinear", 33), ("spline", 9)])
@pytest.mark.parametrize("mode", ["side-by-side", "quad-buffer", "top-bottom"])
def test_a_mesh_that_samples_a_homography_matches_it(
    output: OffscreenOutput, interpolation: str, nodes: int, mode: str
) -> None:
    settings = CompositorSettings(
        mode=mode, size_px=SPLIT[mode], background_rgb=BACKGROUND, swap_eyes=True,
        left=EyeTransform(mesh=_mesh_of(LEFT_CORNERS, nodes, nodes, interpolation)),
        right=EyeTransform(corners_px=RIGHT_CORNERS),
    )  # fmt: skip
    output.settings = settings
    output.render(StereoPlan.of("smooth", 0))
    shown = _regions(settings, output.read_all())
    for eye, corners, image in (("left", LEFT_CORNERS, smooth_image(2)), ("right", RIGHT_CORNERS, smooth_image(1))):
        expected, inside = _reference(image, corners, (160, 120))
        assert np.abs(shown[eye].astype(int)[inside] - expected[inside]).max() <= 1, (eye, interpolation)
        outside = cv2.dilate(quad_mask(corners, (160, 120)), np.ones((5, 5), np.uint8)) == 0
        assert np.all(shown[eye][outside] == BACKGROUND_CODES), eye


@pytest.mark.gl
def test_a_mirrored_eye_places_the_mirrored_picture_on_its_corners(output: OffscreenOutput) -> None:
    settings = CompositorSettings(
        mode="side-by-side", size_px=SPLIT["side-by-side"], background_rgb=BACKGROUND,
        left=EyeTransform(mirror_h=True, corners_px=LEFT_CORNERS),
        right=EyeTransform(mirror_h=True, mirror_v=True, mesh=_mesh_of(RIGHT_CORNERS, 33, 33, "bilinear")),
    )  # fmt: skip
    output.settings = settings
    output.render(StereoPlan.of("smooth", 0))
    shown = _regions(settings, output.read_all())
    for eye, corners, picture in (("left", LEFT_CORNERS, smooth_image(1)[:, ::-1]),
                                  ("right", RIGHT_CORNERS, smooth_image(2)[::-1, ::-1])):  # fmt: skip
        expected, inside = _reference(np.ascontiguousarray(picture), corners, (160, 120))
        assert np.abs(shown[eye].astype(int)[inside] - expected[inside]).max() <= 1, eye


@pytest.mark.gl
@pytest.mark.parametrize("geometry", ["corners", "mesh"])
def test_the_spot_moves_with_the_image_and_the_photodiode_patch_stays(gl_ctx: object, geometry: str) -> None:
    left = (EyeTransform(corners_px=LEFT_CORNERS) if geometry == "corners"
            else EyeTransform(mesh=_mesh_of(LEFT_CORNERS, 33, 33, "bilinear")))  # fmt: skip
    settings = CompositorSettings(
        mode="quad-buffer", size_px=(160, 120), photodiode=PhotodiodePatch(corner="bottom-right", size_px=10),
        left=left, texture_filter="nearest",
    )  # fmt: skip
    black = np.zeros((1, 72, 96, 3), np.uint8)
    spot = OverlayState(fixation=FixationSpot(x=0.5, y=0.5, radius=0.04, luminance=0.5), photodiode_white=True)
    with OffscreenOutput(settings, ctx=gl_ctx) as out:
        out.preload(ArraySource.from_rgb(black, black.copy(), stimulus_id="black", display_aspect=4 / 3))
        out.render(StereoPlan.of("black", 0, overlays=spot))
        left, right = out.read("left"), out.read("right")
    # unwarped, the spot's centre is at (120, 30) of the 160x120 view: 3/4 and 1/4 of the picture
    square = np.float32([[0, 0], [1, 0], [1, 1], [0, 1]])
    matrix = cv2.getPerspectiveTransform(square, np.float32(LEFT_CORNERS))
    expected = cv2.perspectiveTransform(np.float32([[[0.75, 0.25]]]), matrix)[0, 0]
    for image, centre in ((left, expected), (right, (120.0, 30.0))):
        rows, cols = np.nonzero(np.all(image[:100] == 128, axis=2))  # the grey disc (the patch is in the bottom rows)
        assert abs(cols.mean() + 0.5 - centre[0]) <= 0.6 and abs(rows.mean() + 0.5 - centre[1]) <= 0.6
        assert np.all(image[110:, 150:] == 255)  # the photodiode patch, in the buffer's corner, unwarped


def _marker_image() -> np.ndarray:
    """A black 96x72 image with a 6x6 white square in each corner."""
    image = np.zeros((EYE[1], EYE[0], 3), np.uint8)
    for y in (0, EYE[1] - 6):
        for x in (0, EYE[0] - 6):
            image[y : y + 6, x : x + 6] = 255
    return image


def marker_centres(
    corners: tuple[tuple[float, float], ...], mode: str, ctx: object = None
) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    """Per image corner: where the homography onto `corners` puts its marker's centre (numpy), and the
    centre of the marker's pixels read back (the left eye, nearest filtering)."""
    settings = CompositorSettings(mode=mode, size_px=SPLIT[mode], texture_filter="nearest",
                                  left=EyeTransform(corners_px=corners))  # fmt: skip
    image = _marker_image()
    with OffscreenOutput(settings, ctx=ctx) as out:
        out.preload(ArraySource.from_rgb(image[None], image[None], stimulus_id="markers", display_aspect=4 / 3))
        out.render(StereoPlan.of("markers", 0))
        shown = _regions(settings, out.read_all())["left"]
    matrix = cv2.getPerspectiveTransform(np.float32([[0, 0], [96, 0], [96, 72], [0, 72]]), np.float32(corners))
    lit = np.all(shown == 255, axis=2)
    found = []
    for u, v in ((3, 3), (93, 3), (93, 69), (3, 69)):  # the markers' centres in image pixels (edges whole)
        x, y, w = matrix.astype(float) @ (u, v, 1.0)
        expected = (x / w, y / w)
        rows, cols = np.nonzero(lit[max(0, round(expected[1]) - 12) : round(expected[1]) + 12,
                                    max(0, round(expected[0]) - 12) : round(expected[0]) + 12])  # fmt: skip
        top, left = max(0, round(expected[1]) - 12), max(0, round(expected[0]) - 12)
        found.append((expected, (float(cols.mean() + left + 0.5), float(rows.mean() + top + 0.5))))
    return found


@pytest.mark.gl
@pytest.mark.parametrize("mode", ["side-by-side", "top-bottom", "quad-buffer"])
def test_the_image_corners_land_where_the_homography_puts_them(gl_ctx: object, mode: str) -> None:
    for expected, shown in marker_centres(LEFT_CORNERS, mode, gl_ctx):
        assert abs(shown[0] - expected[0]) <= 0.5 and abs(shown[1] - expected[1]) <= 0.5, (expected, shown)


@pytest.mark.gl
def test_the_tag_is_warped_with_the_image(output: OffscreenOutput) -> None:
    """The tagged 160x120 stimulus fills a 160x120 buffer texel for texel, so the unwarped picture
    (image and tag) is itself the reference OpenCV warps."""
    plain = CompositorSettings(mode="quad-buffer", size_px=(160, 120), background_rgb=BACKGROUND, tag_overlay=True)
    output.settings = plain
    output.render(StereoPlan.of("tagged", 0))
    picture = output.read("left")
    output.settings = dataclasses.replace(plain, left=EyeTransform(corners_px=LEFT_CORNERS))
    output.render(StereoPlan.of("tagged", 0))
    warped = output.read("left").astype(int)
    source = np.float32([[0, 0], [160, 0], [160, 120], [0, 120]]) - 0.5
    matrix = cv2.getPerspectiveTransform(source, np.float32(LEFT_CORNERS) - 0.5)
    expected = cv2.warpPerspective(picture, matrix, (160, 120), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    tag_box = np.zeros((120, 160), np.uint8)
    tag_box[:48, :64] = 1  # the tag's box in the unwarped picture: 64x48 at its top-left
    edge = cv2.warpPerspective(
        cv2.dilate(tag_box, np.ones((3, 3))) - cv2.erode(tag_box, np.ones((3, 3))), matrix, (160, 120)
    )
    inside = cv2.erode(quad_mask(LEFT_CORNERS, (160, 120)), np.ones((5, 5), np.uint8)).astype(bool)
    compared = inside & (cv2.dilate(edge, np.ones((3, 3))) == 0)  # not where the tag meets the image
    on_tag = compared & (cv2.warpPerspective(tag_box, matrix, (160, 120), flags=cv2.INTER_NEAREST) == 1)
    assert on_tag.sum() > 1500  # most of the warped tag is compared
    assert np.abs(warped[compared] - expected[compared].astype(int)).max() <= 2


@pytest.mark.gl
def test_the_tags_of_warped_eyes_are_read_back_unwarped(output: OffscreenOutput) -> None:
    strong = ((40.0, 20.0), (300.0, 0.0), (310.0, 240.0), (10.0, 215.0))  # a 320x240 region
    settings = CompositorSettings(
        mode="side-by-side", size_px=(640, 240), swap_eyes=True, left=EyeTransform(corners_px=strong),
        right=EyeTransform(mirror_h=True, mesh=_mesh_of(strong, 9, 9, "spline")),
    )  # fmt: skip
    output.settings = settings
    output.render(StereoPlan.of("tagged", 0))
    images = output.read_all()
    readings = read_tags(TagSample(vsync=0, trial_id=1, frame=0, images=images, settings=settings))
    assert [(r.display_eye, r.tag_eye, r.tag_index, r.mirrored_h, r.ok) for r in readings] == [
        ("left", "right", 0, False, True), ("right", "left", 0, True, True)]  # fmt: skip
    unwarped = dataclasses.replace(settings, left=EyeTransform(), right=EyeTransform(mirror_h=True))
    plain = read_tags(TagSample(vsync=0, trial_id=1, frame=0, images=images, settings=unwarped))
    assert not any(reading.ok for reading in plain)  # read as if unwarped, the warped tags are not found
