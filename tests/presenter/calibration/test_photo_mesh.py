"""A mesh from synthetic photographs of the dot grid projected through a curving lens (a known smooth
warp no homography has: the homography of a rear projection, then a radial curve in the photo; lens
blur, ambient light, sensor noise): the mesh reproduces where the picture lands within 0.5 px
everywhere in the common rectangle, where the corners' homography is off by more than 3 px; and
`calibrate-display geometry --mesh` writes the mesh files the rig's `mesh = "FILE"` reads."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import cv2
import numpy as np
import pytest

from presenter.calibration import DotGrid, screen_meshes
from presenter.calibration.photo_geometry import apply_homography, find_dots, screen_geometry
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.warp import homography, mesh_points
from presenter.rig import load_rig
from presenter.rig.geometry import Mesh, read_mesh
from tests.presenter.calibration.test_command import RIG, _run
from tests.presenter.calibration.test_photo_geometry import MIRRORED

SIZE = (512, 384)
PHOTO = (800, 600)
# the rear projection's homographies (of a 1024x768 buffer onto a 1600x1200 photo) at half the sides
TRUTH = {eye: np.diag([0.5, 0.5, 1.0]) @ h @ np.diag([2.0, 2.0, 1.0]) for eye, h in MIRRORED.items()}
CENTRE, CURVE = np.array([400.0, 300.0]), 0.08  # the lens: p -> c + (p - c)(1 + k |p - c|^2 / 500^2)
GRID = DotGrid(size_px=SIZE)


def _curved(points: np.ndarray) -> np.ndarray:
    offset = points - CENTRE
    return CENTRE + offset * (1.0 + CURVE * np.sum((offset / 500.0) ** 2, axis=-1, keepdims=True))


def _uncurved(points: np.ndarray) -> np.ndarray:
    """The curve's inverse (a fixed point: the curve moves points by less than a tenth of their offset)."""
    guess = points.copy()
    for _ in range(12):
        guess -= _curved(guess) - points
    return guess


def _buffer_of(eye: str, photo_points: np.ndarray) -> np.ndarray:
    """The true buffer point (pixel edges whole) that lands at each photo point."""
    return apply_homography(np.linalg.inv(TRUTH[eye]), _uncurved(photo_points))


def curved_photo(eye: str, seed: int) -> np.ndarray:
    """What the camera sees of the eye's grid: each photo pixel shows the buffer point landing there."""
    xs, ys = np.meshgrid(np.arange(PHOTO[0], dtype=float), np.arange(PHOTO[1], dtype=float))
    shown = _buffer_of(eye, np.stack([xs.ravel(), ys.ravel()], axis=1)) - 0.5  # OpenCV's centres are whole
    maps = shown.reshape(PHOTO[1], PHOTO[0], 2).astype(np.float32)
    image = cv2.remap(GRID.image().astype(np.float32), maps[..., 0], maps[..., 1], cv2.INTER_LINEAR)
    blurred = cv2.GaussianBlur(image, (0, 0), 1.5) * 0.8 + 20.0
    noisy = blurred + np.random.default_rng(seed).normal(0.0, 3.0, blurred.shape)
    return np.clip(noisy, 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def photos() -> dict[str, np.ndarray]:
    return {eye: curved_photo(eye, seed) for seed, eye in enumerate(TRUTH)}


def test_the_mesh_reproduces_a_curving_lens_that_the_homography_cannot(photos: dict[str, np.ndarray]) -> None:
    dots = {eye: find_dots(photo, GRID, where=eye) for eye, photo in photos.items()}
    geometry = screen_geometry(dots, {"left": GRID, "right": GRID}, camera=None, aspect=4 / 3)
    meshes = screen_meshes(geometry, {"left": GRID, "right": GRID})
    u, v = np.meshgrid(np.linspace(0.0, 1.0, 41), np.linspace(0.0, 1.0, 31))
    uv = np.stack([u, v], axis=-1)
    top_left, top_right, _, bottom_left = geometry.rectangle_photo
    photo_points = top_left + u[..., None] * (top_right - top_left) + v[..., None] * (bottom_left - top_left)
    for eye, mesh in meshes.items():
        truth = _buffer_of(eye, photo_points.reshape(-1, 2)).reshape(uv.shape)
        rows, cols = mesh.nodes_px.shape[:2]
        assert (rows, cols) == (2 * GRID.rows - 1, 2 * GRID.cols - 1)
        as_rig = Mesh(source="fitted", rows=rows, cols=cols, interpolation="spline",
                      points_px=tuple((float(x), float(y)) for x, y in mesh.nodes_px.reshape(-1, 2)))  # fmt: skip
        by_mesh = np.hypot(*np.moveaxis(mesh_points(as_rig, uv) - truth, -1, 0))
        corners = [(float(x), float(y)) for x, y in geometry.corners_px[eye]]
        matrix = homography(((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)), corners)
        projected = np.concatenate([uv, np.ones(u.shape + (1,))], axis=-1) @ matrix.T
        by_corners = np.hypot(*np.moveaxis(projected[..., :2] / projected[..., 2:] - truth, -1, 0))
        assert by_mesh.max() < 0.5, (eye, float(by_mesh.max()))
        assert by_corners.max() > 3.0, (eye, float(by_corners.max()))  # the lens bends what a homography cannot
        assert mesh.predicted_px < 0.5 and geometry.residuals_px[eye] > 1.0


def test_geometry_mesh_writes_mesh_files_the_rig_reads(tmp_path: Path, photos: dict[str, np.ndarray]) -> None:
    rig = tmp_path / "lab.toml"
    rig.write_text(RIG + "corners_px = [[1.0, 1.0], [511.0, 0.0], [512.0, 384.0], [0.0, 383.0]]\n")
    for eye, photo in photos.items():
        cv2.imwrite(str(tmp_path / f"{eye}.png"), photo)
    done = _run("geometry", "--rig", str(rig), "--photo-left", str(tmp_path / "left.png"),
                "--photo-right", str(tmp_path / "right.png"), "--mesh", "--json")  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    copy = tmp_path / "lab-calibrated.toml"
    assert result["written"] == [str(tmp_path / f"lab-calibrated-{eye}-mesh.json") for eye in ("left", "right")] + [
        str(copy)]  # fmt: skip
    assert all(value < 0.5 for value in result["mesh_predicted_px"].values())
    data = tomllib.loads(copy.read_text())
    loaded = load_rig(copy)
    for eye in ("left", "right"):
        table = data["eyes"][eye]
        assert table["mesh"] == f"lab-calibrated-{eye}-mesh.json" and "corners_px" not in table
        assert table["mirror_h"] is True  # a rear projection: the mesh is the mirrored picture's
        assert getattr(loaded.eyes, eye).mesh == str(tmp_path / table["mesh"])
        mesh = read_mesh(tmp_path / table["mesh"], f"eyes.{eye}")
        assert (mesh.rows, mesh.cols, mesh.interpolation) == (11, 17, "spline")
        file = json.loads((tmp_path / table["mesh"]).read_text())
        assert file["points_px"][0] == list(mesh.points_px[0])
    settings = CompositorSettings.from_rig(loaded)  # the presenter draws it
    assert settings.transform("left").mesh is not None
