"""The eye cameras without GL: scaling a calibrated camera, the distortion map, the off-axis display frusta,
and the screen box the renderer limits its work to."""

from __future__ import annotations

import numpy as np
import pytest

from authoring.errors import RenderError
from authoring.geometry.camera import Camera
from authoring.model.fk import Kinematics
from authoring.model.library import load_model
from authoring.model.rotations import rigid_transform
from authoring.render.cameras import display_cameras, eye_camera
from authoring.render.example import synthetic_grasp
from authoring.render.meshes import actor_geometry, node_matrices, screen_box
from authoring.render.scene import DisplayGeometry, MaterialSpec

CAMERA = Camera.looking_at((0.05, 0.1, 0.7), (0.0, 0.0, 0.0), image_size=(768, 288), fov_deg=40.0,
                           principal_point=(371.2, 150.9))  # fmt: skip
POINTS = np.random.default_rng(3).uniform(-0.1, 0.1, (20, 3))


def test_a_camera_drawn_at_half_size_projects_to_the_scaled_pixels() -> None:
    eye = eye_camera(CAMERA, (384, 144), "test")
    full = CAMERA.project(POINTS)
    assert np.allclose(
        eye.project(POINTS), (full + 0.5) * 0.5 - 0.5, atol=1e-9
    )  # pixel centres scale about (-0.5, -0.5)
    assert eye.render_size == (384, 144) and not eye.has_distortion


def test_an_eye_size_of_another_aspect_is_refused() -> None:
    with pytest.raises(RenderError, match=r"eye_size 384x150 does not match the cameras' aspect \(image size 768x288\): "
                                          r"expected a uniform scale of the image size, e.g. 384x144"):  # fmt: skip
        eye_camera(CAMERA, (384, 150), "scene 's.toml' [cameras] left")


def test_the_distortion_map_undoes_the_lens_model_at_every_pixel() -> None:
    camera = Camera(**{**{n: getattr(CAMERA, n) for n in ("image_size", "fov_deg", "principal_point", "euler_deg", "position")},
                       "k1": -0.2, "k2": 0.03})  # fmt: skip
    eye = eye_camera(camera, (768, 288), "test")
    assert eye.distortion_map is not None and eye.distortion_map.shape == (288, 768, 2)
    width, height = eye.render_size
    assert width > 768 and height > 288  # barrel distortion reads outside the undistorted frame
    ox, oy = eye.render_offset
    rng = np.random.default_rng(0)
    for u, v in rng.uniform([0, 0], [767, 287], (50, 2)).astype(int):
        mu, mv = eye.distortion_map[v, u] - np.array([ox, oy])  # the undistorted pinhole pixel
        x, y = (mu - eye.cx) / eye.fx, (mv - eye.cy) / eye.fy
        r2 = x * x + y * y
        scale = 1 - 0.2 * r2 + 0.03 * r2 * r2
        assert abs(eye.fx * x * scale + eye.cx - u) < 1e-3 and abs(eye.fy * y * scale + eye.cy - v) < 1e-3


def test_a_distortion_that_cannot_be_inverted_is_refused() -> None:
    fields = {n: getattr(CAMERA, n) for n in ("image_size", "fov_deg", "principal_point", "euler_deg", "position")}
    with pytest.raises(RenderError, match="distortion k1 = -3 cannot be inverted"):
        eye_camera(Camera(**fields, k1=-3.0), (768, 288), "test")


DISPLAY = DisplayGeometry(interocular_m=0.064, screen_size_m=(0.48, 0.18), distance_m=0.57, head_m=(0.02, -0.01, 0.03))


def test_display_cameras_are_parallel_off_axis_frusta_through_the_screen() -> None:
    left, right = display_cameras(DISPLAY, (768, 288), "test")
    assert np.allclose(left.camera.R, right.camera.R)  # parallel axes: never toe-in
    assert np.allclose(left.camera.R @ [0, 0, -1], [0, 0, 1])  # looking at the screen (world -z)
    assert left.camera.position[0] < right.camera.position[0]
    on_screen = np.column_stack([np.random.default_rng(1).uniform(-0.2, 0.2, (10, 2)), np.zeros(10)])
    assert np.allclose(left.project(on_screen), right.project(on_screen), atol=1e-9)  # zero disparity on the screen
    corners = np.array([[-0.24, 0.09, 0.0], [0.24, -0.09, 0.0]])
    assert np.allclose(left.project(corners), [[-0.5, -0.5], [767.5, 287.5]], atol=1e-9)  # the screen is the image
    for z, sign in ((0.1, 1), (-0.3, -1)):
        point = np.array([[0.01, 0.02, z]])
        disparity = left.project(point)[0] - right.project(point)[0]
        assert np.sign(disparity[0]) == sign and abs(disparity[1]) < 1e-9  # crossed in front, uncrossed behind


def test_a_display_eye_size_must_have_the_screens_aspect() -> None:
    with pytest.raises(RenderError, match=r"eye_size 768x576 does not match the screen's aspect \(0.48 x 0.18 m\)"):
        display_cameras(DISPLAY, (768, 576), "test")
    with pytest.raises(RenderError, match="puts the eyes at or behind the screen"):
        display_cameras(DisplayGeometry(interocular_m=0.06, screen_size_m=(0.48, 0.18), distance_m=0.5, head_m=(0, 0, -0.6)),
                        (768, 288), "test")  # fmt: skip


def test_the_screen_box_holds_every_vertex_of_every_actor() -> None:
    model = load_model("hand-right")
    geometry = actor_geometry("hand", model, MaterialSpec(), [], "test")
    poses = synthetic_grasp(frames=20).frames(model)
    matrices = node_matrices(Kinematics(model), poses.dofs_rad, rigid_transform(poses.positions_m, poses.quaternions_wxyz),
                             geometry)  # fmt: skip
    eye = eye_camera(CAMERA, (768, 288), "test")
    rows, weights = geometry.vertices[:, 8:12].astype(int), geometry.vertices[:, 12:16].astype(np.float64)
    local = np.column_stack([geometry.vertices[:, :3], np.ones(len(rows))])
    seen = 0
    for frame in range(20):
        box = screen_box([geometry], [matrices[frame]], eye.camera.R, np.asarray(eye.camera.position),
                         (eye.fx, eye.fy, eye.cx, eye.cy), (768, 288), 0.01)  # fmt: skip
        row_matrices = np.swapaxes(matrices[frame][:, :4, :], 1, 2).astype(np.float64)  # texels are columns
        xyz = np.einsum("vk,vkij,vj->vi", weights, row_matrices[rows], local)[:, :3]  # skinned vertices blend rows
        uv = eye.project(xyz)
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < 768) & (uv[:, 1] >= 0) & (uv[:, 1] < 288)
        if not inside.any():
            continue
        assert box is not None
        seen += 1
        u0, v0, u1, v1 = box
        assert (
            np.all(uv[inside, 0] >= u0)
            and np.all(uv[inside, 0] <= u1)
            and np.all(uv[inside, 1] >= v0)
            and np.all(uv[inside, 1] <= v1)
        )
        assert (u1 - u0) * (v1 - v0) < 768 * 288  # and it is a real saving, not the whole image
    assert seen > 10
