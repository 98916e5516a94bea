"""A rendered PAL-field rig against a known truth: 768x288 per eye of a 4:3 picture (fy = fx / 2).

The truth is a stereo pair of field cameras (K = [[900, 0, 371.5], [0, 450, 151.25], ...], a PAL field's).
Spheres at known points are rendered through it (llvmpipe); their centroids must land where OpenCV's
cv2.projectPoints puts the centres, lens distortion (all eight coefficients) included. Then the chain:
the centroids are the clicks, `authoring calibrate --fit-pixel-aspect` calibrates each eye,
the clicks triangulate to the known points, and a scene rendered through the calibrated cameras into a
catalog draws a known point where the calibrated model says, at a display aspect of 4/3.
"""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring.cli import main
from authoring.geometry.camera import Camera
from authoring.geometry.files import read_camera
from authoring.geometry.triangulation import triangulate
from authoring.render.job import prepare
from authoring.render.pipeline import render_frames, render_stimulus
from authoring.render.scene import load_scene
from protocol.stimulus import read_catalog, read_entry_manifest
from tests.authoring.render.scenes import centroids_near, spheres_scene, write_cameras

pytestmark = pytest.mark.gl

PAL_SIZE = (768, 288)
PAL_K = np.array([[900.0, 0.0, 371.5], [0.0, 450.0, 151.25], [0.0, 0.0, 1.0]])
EIGHT = np.array([-0.12, 0.03, 0.001, -0.0008, 0.005, 0.01, -0.004, 0.002])  # k1 k2 p1 p2 k3 k4 k5 k6


def _pair(distortion: np.ndarray) -> tuple[Camera, Camera]:
    """Field cameras 120 mm apart, 0.8 m from the origin, both with the PAL field's K."""
    cams = []
    for side in (-1.0, 1.0):
        pose = Camera.looking_at((side * 0.06, 0.08, 0.8), (0.0, 0.0, 0.0), image_size=PAL_SIZE, fov_deg=46.0)
        cams.append(Camera.from_krt(PAL_K, pose.R, pose.t, image_size=PAL_SIZE, distortion=distortion))
    return cams[0], cams[1]


def _grid() -> np.ndarray:
    """18 sphere centres in two staggered layers (apart by >= 40 px in the image): a non-planar object."""
    front = [(x, y, 0.06) for x in (-0.1, 0.0, 0.1) for y in (-0.07, 0.0, 0.07)]
    back = [(x + 0.05, y + 0.035, -0.06) for x in (-0.1, 0.0, 0.1) for y in (-0.07, 0.0, 0.07)]
    return np.array(front + back)


def _opencv(camera: Camera, xyz: np.ndarray) -> np.ndarray:
    cv = camera.to_opencv()
    return cv2.projectPoints(xyz, cv["rvec"], cv["tvec"], cv["camera_matrix"], cv["dist_coeffs"])[0].reshape(-1, 2)


def test_spheres_land_where_opencv_projects_them_through_a_distorted_pal_field(gl_ctx: Any, tmp_path: Path) -> None:
    left, right = _pair(EIGHT)
    write_cameras(tmp_path, left, right)
    centres = _grid()
    job = prepare(load_scene(spheres_scene(tmp_path, centres)))
    assert job.eye_size == PAL_SIZE and job.display_aspect == Fraction(4, 3)
    images = next(render_frames(job, 0, 1))
    worst = 0.0
    for image, camera in zip(images, (left, right), strict=True):
        expected = _opencv(camera, centres)
        assert np.all((expected > 14) & (expected < np.array(PAL_SIZE) - 14)), "every sphere inside the image"
        worst = max(worst, float(np.linalg.norm(centroids_near(image, expected) - expected, axis=1).max()))
    print(f"rendered sphere centres vs cv2.projectPoints through the distorted PAL field: {worst:.3f} px at most")
    assert worst <= 0.5, f"sphere centre off by {worst:.3f} px"
    # Drawn as square pixels or without the lens, the spheres would be off by more than the tolerance.
    square = Camera.from_krt(PAL_K * [[1, 1, 1], [1, 2, 1], [1, 1, 1]], left.R, left.t, image_size=PAL_SIZE,
                             distortion=EIGHT)  # fmt: skip
    pinhole = Camera.from_krt(PAL_K, left.R, left.t, image_size=PAL_SIZE)
    assert np.abs(square.project(centres) - _opencv(left, centres)).max() > 20.0
    assert np.abs(pinhole.project(centres) - _opencv(left, centres)).max() > 0.9


def test_calibrate_track_render_catalog_of_a_pal_take(gl_ctx: Any, tmp_path: Path) -> None:
    truth = _pair(np.zeros(0))  # a pinhole: 18 clicks in the middle of the field cannot pin down k2
    take = tmp_path / "take"
    take.mkdir()
    write_cameras(take, *truth)
    centres = _grid()
    images = next(render_frames(prepare(load_scene(spheres_scene(take, centres))), 0, 1))
    clicks = [centroids_near(image, camera.project(centres)) for image, camera in zip(images, truth, strict=True)]
    # calibrate: the rendered centroids are the clicks
    calibrated = []
    for eye, uv in zip(("left", "right"), clicks, strict=True):
        points = tmp_path / f"{eye}.points.json"
        points.write_text(json.dumps({"image_size": list(PAL_SIZE), "points": [
            {"xyz": p.tolist(), "uv": q.tolist()} for p, q in zip(centres, uv, strict=True)]}))  # fmt: skip
        out = tmp_path / f"{eye}.cam.json"
        assert main(["calibrate", str(points), "--out", str(out), "--fit-pixel-aspect"]) == 0
        calibrated.append(read_camera(out)[0])
    rng = np.random.default_rng(11)
    held_out = rng.uniform([-0.12, -0.08, -0.07], [0.15, 0.1, 0.07], (200, 3))
    errors = [
        np.linalg.norm(c.project(held_out) - t.project(held_out), axis=1)
        for c, t in zip(calibrated, truth, strict=True)
    ]
    print(
        "held-out projection error of the calibrated PAL cameras, px (max per eye):", [float(e.max()) for e in errors]
    )
    assert max(e.max() for e in errors) < 0.5
    for camera in calibrated:
        assert camera.pixel_aspect == pytest.approx(0.5, abs=2e-3)
    # track: the clicks of both eyes triangulate to the known centres
    tri = triangulate(calibrated[0], calibrated[1], clicks[0], clicks[1])
    assert np.abs(tri.xyz - centres).max() < 1e-3  # 1 mm at 0.8 m
    # render -> catalog through the calibrated cameras: a known point lands where they say, shown at 4:3
    shot = tmp_path / "shot"
    shot.mkdir()
    write_cameras(shot, *calibrated)
    point = np.array([[0.02, -0.01, 0.03]])
    job = prepare(load_scene(spheres_scene(shot, point)))
    render_stimulus(job, catalog=tmp_path / "catalog", stimulus_id="pal")
    images = next(render_frames(job, 0, 1))
    for image, camera in zip(images, calibrated, strict=True):
        expected = camera.project(point)
        assert np.linalg.norm(centroids_near(image, expected) - expected) <= 0.5
    entry = read_catalog(tmp_path / "catalog").lookup("pal")
    manifest = read_entry_manifest(tmp_path / "catalog", entry)  # type: ignore[arg-type]
    assert manifest.display_aspect == Fraction(4, 3)
