"""The render's two eye cameras: calibrated cameras scaled to the eye size, or off-axis display frusta.

An `EyeCamera` is what one eye is drawn through: the camera's pose (OpenGL view matrix), the
intrinsics of the image it is drawn into (`fx`, `fy`, `cx`, `cy` in pixels of that image, the
project's pixel convention: (0, 0) is the centre of the top-left pixel, v down; fy = fx * the camera's
pixel aspect, so a PAL field's camera, fy = fx / 2, draws 768x288 pixels that show a 4:3 picture) and,
when the camera has lens distortion (any of OpenCV's k1 k2 p1 p2 k3 k4 k5 k6), the map that takes every
output pixel to where it samples the undistorted drawing: the renderer's second pass samples the
drawing there (`authoring.render.gl`). Without distortion the drawing is the output; with it the
drawing is a larger pinhole image (`render_size`, principal point shifted by `render_offset`) that
covers every pixel the map reads.

A display geometry becomes two pinhole cameras with parallel axes (never toe-in) whose image plane is
the screen: each eye's frustum is asymmetric, so a point on the screen plane lands on the same pixel
in both eyes (zero disparity), a point in front of it has crossed disparity (further right in the
left eye) and a point behind it uncrossed disparity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from authoring.errors import RenderError
from authoring.geometry import projection as pj
from authoring.geometry.camera import Camera
from authoring.render.scene import DisplayGeometry

__all__ = ["EyeCamera", "EyeConstants", "display_cameras", "eye_camera", "eye_constants", "scale_check"]

Array = NDArray[np.float64]
MAX_RENDER_GROWTH = 3.0  # a distorted eye's undistorted drawing may be at most this many times the eye size
_UNDISTORT_TOLERANCE_PX = 1e-3


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class EyeCamera:
    """One eye as the renderer draws it (see the module docstring)."""

    camera: Camera  # pose (and, for checks, the model the output must agree with)
    eye_size: tuple[int, int]
    fx: float
    fy: float
    cx: float  # of the output image
    cy: float
    distortion: tuple[float, ...] = tuple(pj.NO_DISTORTION)  # OpenCV's k1 k2 p1 p2 k3 k4 k5 k6
    render_size: tuple[int, int] = (0, 0)
    render_offset: tuple[float, float] = (0.0, 0.0)
    distortion_map: NDArray[np.float32] | None = None  # (H, W, 2): output pixel -> drawing pixel (u, v)

    @property
    def has_distortion(self) -> bool:
        return self.distortion_map is not None

    def project(self, xyz: Array) -> Array:
        """World points (N, 3) -> output pixels (N, 2), distortion included (what the render must show)."""
        cam = self.camera.to_camera_frame(xyz)
        xn = pj.distort_normalised(cam[:, :2] / cam[:, 2:3], np.asarray(self.distortion))
        return np.column_stack([self.fx * xn[:, 0] + self.cx, self.fy * xn[:, 1] + self.cy])

    def view(self) -> Array:
        """World-to-eye (4, 4), OpenGL's eye convention (looking down -z, y up)."""
        return self.camera.opengl_view()

    def projection(self, near_m: float, far_m: float) -> Array:
        """Eye-to-clip (4, 4) onto the drawing (`render_size`), principal point included."""
        width, height = self.render_size
        ox, oy = self.render_offset
        cx, cy = self.cx + ox, self.cy + oy
        n, f = near_m, far_m
        return np.array(
            [
                [2.0 * self.fx / width, 0.0, 1.0 - 2.0 * (cx + 0.5) / width, 0.0],
                [0.0, 2.0 * self.fy / height, 2.0 * (cy + 0.5) / height - 1.0, 0.0],
                [0.0, 0.0, -(f + n) / (f - n), -2.0 * f * n / (f - n)],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )


def scale_check(image_size: tuple[int, int], eye_size: tuple[int, int], where: str) -> tuple[float, float]:
    """The (x, y) scale from a camera's image to the eye size; refused unless it is uniform to a pixel."""
    (iw, ih), (ew, eh) = image_size, eye_size
    sx, sy = ew / iw, eh / ih
    if abs(ih * sx - eh) > 1.0 or abs(iw * sy - ew) > 1.0:
        suggestion = f"{ew}x{max(1, round(ih * sx))}"
        raise RenderError(
            f"{where}: eye_size {ew}x{eh} does not match the cameras' aspect (image size {iw}x{ih}): "
            f"expected a uniform scale of the image size, e.g. {suggestion}"
        )
    return sx, sy


def _coefficients(camera: Camera) -> str:
    return ", ".join(
        f"{name} = {value:g}" for name, value in zip(pj.DISTORTION_NAMES, camera.distortion, strict=True) if value
    )


def _distortion(camera: Camera, fx: float, fy: float, cx: float, cy: float, eye_size: tuple[int, int],
                where: str) -> tuple[NDArray[np.float32], tuple[int, int], tuple[float, float]]:  # fmt: skip
    """The output-to-drawing map, and the drawing's size and principal-point offset."""
    width, height = eye_size
    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    xd = np.column_stack([(u.ravel() - cx) / fx, (v.ravel() - cy) / fy])
    xn = pj.undistort_normalised(xd, camera.distortion, iterations=50)
    back = pj.distort_normalised(xn, camera.distortion)
    if not np.all(np.isfinite(xn)) or np.abs((back - xd) * [fx, fy]).max() > _UNDISTORT_TOLERANCE_PX:
        raise RenderError(
            f"{where}: distortion {_coefficients(camera)} cannot be inverted over the "
            f"{width}x{height} image: expected the mild distortion of a calibrated lens"
        )
    pixels = np.column_stack([fx * xn[:, 0] + cx, fy * xn[:, 1] + cy])
    low = np.floor(pixels.min(axis=0)) - 2.0
    high = np.ceil(pixels.max(axis=0)) + 2.0
    size = (int(high[0] - low[0]) + 1, int(high[1] - low[1]) + 1)
    if size[0] > MAX_RENDER_GROWTH * width or size[1] > MAX_RENDER_GROWTH * height:
        raise RenderError(
            f"{where}: distortion {_coefficients(camera)} needs an undistorted drawing of "
            f"{size[0]}x{size[1]} for a {width}x{height} eye: expected at most {MAX_RENDER_GROWTH:g} times the eye size"
        )
    offset = (-float(low[0]), -float(low[1]))
    mapped = (pixels + np.array(offset)).reshape(height, width, 2).astype(np.float32)
    return mapped, size, offset


def eye_camera(camera: Camera, eye_size: tuple[int, int], where: str) -> EyeCamera:
    """A calibrated camera drawn at `eye_size` (a uniform scale of its image size, checked), its pixel
    aspect and distortion included."""
    sx, sy = scale_check(camera.image_size, eye_size, where)
    pcx, pcy = camera.principal_point
    fx, fy = camera.focal_px * sx, camera.focal_y_px * sy
    cx, cy = (pcx + 0.5) * sx - 0.5, (pcy + 0.5) * sy - 0.5
    if not camera.has_distortion:
        return EyeCamera(camera=camera, eye_size=eye_size, fx=fx, fy=fy, cx=cx, cy=cy, render_size=eye_size)
    mapped, size, offset = _distortion(camera, fx, fy, cx, cy, eye_size, where)
    return EyeCamera(
        camera=camera, eye_size=eye_size, fx=fx, fy=fy, cx=cx, cy=cy, distortion=tuple(camera.distortion.tolist()),
        render_size=size, render_offset=offset, distortion_map=mapped,
    )  # fmt: skip


def display_cameras(display: DisplayGeometry, eye_size: tuple[int, int], where: str) -> tuple[EyeCamera, EyeCamera]:
    """The left and right eyes of a display geometry, drawn at `eye_size` (whose aspect must be the screen's)."""
    width_m, height_m = display.screen_size_m
    width, height = eye_size
    px_x, px_y = width / width_m, height / height_m
    if abs(width * height_m / width_m - height) > 1.0:
        raise RenderError(
            f"{where}: eye_size {width}x{height} does not match the screen's aspect ({width_m:g} x {height_m:g} m): "
            f"expected square pixels, e.g. {width}x{max(1, round(px_x * height_m))}"
        )
    hx, hy, hz = display.head_m
    distance = display.distance_m + hz
    if distance <= 0:
        raise RenderError(
            f"{where}: head_m z = {hz:g} puts the eyes at or behind the screen (distance_m {display.distance_m:g})"
        )
    eyes = []
    for side in (-0.5, 0.5):
        ex, ey = hx + side * display.interocular_m, hy
        camera = Camera(
            image_size=eye_size,
            fov_deg=math.degrees(2.0 * math.atan(width / 2.0 / (distance * px_x))),
            principal_point=((ex + width_m / 2.0) * px_x - 0.5, (height_m / 2.0 - ey) * px_y - 0.5),
            euler_deg=(180.0, 0.0, 0.0),  # camera x = world x, camera y (down) = world -y, looking down world -z
            position=(ex, ey, distance),
        )
        eyes.append(
            EyeCamera(
                camera=camera,
                eye_size=eye_size,
                fx=distance * px_x,
                fy=distance * px_y,
                cx=camera.principal_point[0],
                cy=camera.principal_point[1],
                render_size=eye_size,
            )  # fmt: skip
        )
    return eyes[0], eyes[1]


@dataclass(frozen=True, slots=True, kw_only=True)
class EyeConstants:
    """What an eye's drawing needs every frame, computed once (the camera's rotation alone costs a
    scipy conversion from Euler angles each time it is asked for)."""

    view: bytes  # (4, 4) float32, column-major: the uniform as written
    projection: bytes
    position: tuple[float, float, float]
    rotation: NDArray[np.float64]  # (3, 3) world to camera
    centre: NDArray[np.float64]  # (3,) the camera centre, world


def eye_constants(eye: EyeCamera, near_m: float, far_m: float) -> EyeConstants:
    """`eye`'s view, projection (between `near_m` and `far_m`), rotation and centre, for the renderer."""
    x, y, z = (float(c) for c in eye.camera.position)
    return EyeConstants(
        view=eye.view().T.astype("f4").tobytes(),
        projection=eye.projection(near_m, far_m).T.astype("f4").tobytes(),
        position=(x, y, z),
        rotation=np.asarray(eye.camera.R, dtype=np.float64),
        centre=np.asarray(eye.camera.position, dtype=np.float64),
    )
