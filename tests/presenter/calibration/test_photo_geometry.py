"""Geometry from synthetic photographs: the dot grid warped by a known homography (noise, lens blur,
a lens's distortion) gives back corners_px within 0.5 px."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.calibration.camera_file import read_camera_intrinsics
from presenter.calibration.dot_grid import DotGrid
from presenter.calibration.photo_geometry import apply_homography, common_rectangle, find_dots, screen_geometry
from presenter.errors import CalibrationError

SIZE = (1024, 768)
PHOTO = (1600, 1200)
BUFFER = np.array([[0, 0], [SIZE[0], 0], [SIZE[0], SIZE[1]], [0, SIZE[1]]], float)
TO_EDGES = np.array([[1, 0, 0.5], [0, 1, 0.5], [0, 0, 1]])  # OpenCV's pixel centres -> the grid's pixel edges
K = np.array([[1400.0, 0.0, 801.0], [0.0, 1400.0, 598.0], [0.0, 0.0, 1.0]])
DISTORTION = np.array([-0.12, 0.05, 0.0005, -0.0003, 0.0, 0.0, 0.0, 0.0])


def _homography(photo_corners: list[list[float]]) -> np.ndarray:
    """Buffer pixels (edges) -> photo pixels, the buffer's TL, TR, BR, BL landing at `photo_corners`."""
    return cv2.getPerspectiveTransform(BUFFER.astype(np.float32), np.array(photo_corners, np.float32)).astype(float)


# A rear projection (mirrored left-right: the buffer's top-left lands top-right), the projectors a little apart.
MIRRORED = {"left": _homography([[1450, 180], [170, 140], [150, 1050], [1430, 1080]]),
            "right": _homography([[1480, 150], [200, 170], [185, 1070], [1500, 1040]])}  # fmt: skip
# Ceiling projectors (upside down) seen from the front.
UPSIDE_DOWN = {"left": _homography([[1400, 1100], [160, 1060], [190, 120], [1440, 170]]),
               "right": _homography([[1420, 1080], [180, 1090], [170, 140], [1460, 120]])}  # fmt: skip


def photo_of(grid: DotGrid, homography: np.ndarray, seed: int, distorted: bool = False) -> np.ndarray:
    """The grid as a camera sees it: warped, lens blur, ambient light, sensor noise (and the lens's distortion)."""
    image = cv2.warpPerspective(grid.image(), homography @ TO_EDGES, PHOTO, flags=cv2.INTER_LINEAR)
    if distorted:  # each distorted pixel shows what the pinhole photo has at its undistorted place
        xs, ys = np.meshgrid(np.arange(PHOTO[0], dtype=np.float64), np.arange(PHOTO[1], dtype=np.float64))
        pixels = np.stack([xs.ravel(), ys.ravel()], axis=1).reshape(-1, 1, 2)
        ideal = cv2.undistortPoints(pixels, K, DISTORTION, P=K).reshape(PHOTO[1], PHOTO[0], 2).astype(np.float32)
        image = cv2.remap(image, ideal[..., 0], ideal[..., 1], cv2.INTER_LINEAR)
    blurred = cv2.GaussianBlur(image.astype(np.float32), (0, 0), 1.5) * 0.8 + 20.0
    noisy = blurred + np.random.default_rng(seed).normal(0.0, 3.0, blurred.shape)
    grey = np.clip(noisy, 0, 255).astype(np.uint8)
    return np.repeat(grey[..., None], 3, axis=2)


def expected_corners(truth: dict[str, np.ndarray], aspect: float, buffer: np.ndarray = BUFFER) -> dict[str, np.ndarray]:
    """Each eye's true corners_px: the true homographies' common rectangle mapped back."""
    rectangle = common_rectangle([apply_homography(h, buffer) for h in truth.values()], aspect)
    return {eye: apply_homography(np.linalg.inv(h), rectangle) for eye, h in truth.items()}


@pytest.mark.parametrize("truth", [MIRRORED, UPSIDE_DOWN], ids=["rear-projection", "ceiling"])
@pytest.mark.parametrize("seed", [0, 1])
def test_corners_px_from_synthetic_photos_within_half_a_pixel(truth: dict[str, np.ndarray], seed: int) -> None:
    grid = DotGrid(size_px=SIZE)
    dots = {eye: find_dots(photo_of(grid, h, seed), grid, where=f"{eye} photo") for eye, h in truth.items()}
    for eye, found in dots.items():  # the dots in the grid's order, whatever the projection's mirroring
        assert np.abs(found - apply_homography(truth[eye], grid.centres_px)).max() < 0.2
    result = screen_geometry(dots, {"left": grid, "right": grid}, camera=None, aspect=4 / 3)
    for eye, expected in expected_corners(truth, 4 / 3).items():
        assert np.abs(result.corners_px[eye] - expected).max() < 0.5
        assert result.residuals_px[eye] < 0.2


def test_a_distorting_lens_is_undone_with_the_camera_file(tmp_path: Path) -> None:
    camera_file = tmp_path / "camera.json"
    camera_file.write_text(json.dumps({"image_size": list(PHOTO), "K": K.tolist(), "distortion": DISTORTION[:5].tolist(),
                                       "R": np.eye(3).tolist(), "t": [0, 0, 0]}))  # fmt: skip
    camera = read_camera_intrinsics(camera_file)
    grid = DotGrid(size_px=SIZE)
    dots = {eye: find_dots(photo_of(grid, h, 3, distorted=True), grid, where=eye) for eye, h in MIRRORED.items()}
    result = screen_geometry(dots, {"left": grid, "right": grid}, camera=camera, aspect=4 / 3)
    ignored = screen_geometry(dots, {"left": grid, "right": grid}, camera=None, aspect=4 / 3)
    for eye, expected in expected_corners(MIRRORED, 4 / 3).items():
        assert np.abs(result.corners_px[eye] - expected).max() < 0.5
        assert np.abs(ignored.corners_px[eye] - expected).max() > 1.0  # the lens matters: without K it is off by more
    assert max(result.residuals_px.values()) < 0.3 < min(ignored.residuals_px.values())


def test_the_common_rectangle_of_two_rectangles() -> None:
    a = np.array([[0, 0], [400, 0], [400, 300], [0, 300]], float)
    b = a + [100, 50]
    rectangle = common_rectangle([a, b], aspect=1.0)  # the overlap is 300 x 250: a square of 250, centred in x
    assert np.abs(rectangle - [[125, 50], [375, 50], [375, 300], [125, 300]]).max() < 1e-5


def test_a_photo_without_the_grid_says_how_many_dots_it_saw() -> None:
    grid = DotGrid(size_px=SIZE)
    photo = photo_of(grid, MIRRORED["left"], 0)
    photo[:, 800:] = 20  # half the grid is off the photo
    with pytest.raises(
        CalibrationError, match=r"left photo: the dot grid was not found: \d+ dots seen of 54 \(9 x 6\)"
    ):
        find_dots(photo, grid, where="left photo")


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ({"image_size": [10, 10]}, r"no 'K'"),
        ({"image_size": [10, 10], "K": [[1, 0], [0, 1]]}, r"K: expected finite numbers of shape \[3, 3\]"),
        ({"image_size": [10, 10], "K": np.eye(3).tolist(), "distortion": [1, 2, 3]}, r"distortion: expected OpenCV"),
    ],
)
def test_a_bad_camera_file_is_one_line(tmp_path: Path, content: dict[str, object], message: str) -> None:
    path = tmp_path / "camera.json"
    path.write_text(json.dumps(content))
    with pytest.raises(CalibrationError, match=message):
        read_camera_intrinsics(path)
