"""The camera model in the paper's parameters, and its conversions (K, R, t; OpenGL; OpenCV).

The paper (section 4.1) parametrises a camera by its projection ``P(theta, xs, ys, xc, yc)``
(horizontal field of view, image size in pixels, principal point) and its viewing transform
``V(rx, ry, rz, tx, ty, tz)`` (Euler angles and camera position). `Camera` stores exactly those,
plus the pixel aspect (``fy = fx * pixel_aspect``; 1, square pixels, by default; 1/2 for one field of
a PAL frame) and OpenCV's distortion coefficients k1, k2, p1, p2, k3, k4, k5, k6 (all 0 by default; the
model is `authoring.geometry.projection`'s), and derives everything else:

- ``K`` (3, 3), ``R`` (3, 3, world to camera) and ``t`` (3,) with ``X_c = R X + t``; ``P = K [R | t]``;
- the OpenGL view matrix that renders through the same camera (`Camera.opengl_view`; the projection,
  principal point and distortion included, is the renderer's: `authoring.render.cameras`);
- OpenCV's camera matrix, distortion coefficients, rvec and tvec (`Camera.to_opencv`).

Conventions (pixels, camera frame, Euler order) are those of `authoring.geometry.projection`: image
origin top-left, v down, (0, 0) the centre of the top-left pixel; camera x right, y down, z forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from authoring.errors import CalibrationError
from authoring.geometry import projection as pj

__all__ = ["MAX_PIXEL_ASPECT", "MIN_PIXEL_ASPECT", "Camera"]

Array = NDArray[np.float64]

# A K matrix read from elsewhere must have no skew to this relative tolerance.
_K_TOLERANCE = 1e-3
# The pixel aspect fy / fx a camera may have: PAL and NTSC fields are 1/2 (or near it), anamorphic
# lenses 4/3 or 2; beyond these bounds a K matrix is a mistake, not a camera.
MIN_PIXEL_ASPECT = 0.1
MAX_PIXEL_ASPECT = 10.0


def _finite_tuple(name: str, value: ArrayLike, size: int) -> tuple[float, ...]:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (size,) or not np.all(np.isfinite(arr)):
        raise CalibrationError(f"camera {name} = {value!r}: expected {size} finite numbers")
    return tuple(float(x) for x in arr)


def _triple(v: Array) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True, slots=True, kw_only=True)
class Camera:
    """A calibrated camera: the paper's parameters plus pixel aspect and optional distortion.

    ``image_size`` is (W, H) in pixels; ``fov_deg`` the horizontal field of view; ``principal_point``
    (cx, cy) in pixels; ``euler_deg`` (rx, ry, rz) the orientation; ``position`` the camera centre in
    world metres; ``pixel_aspect`` fy / fx (a pixel's width over its height: 1/2 for pixels twice as tall
    as wide); ``k1`` ... ``k6``, ``p1``, ``p2`` OpenCV's distortion coefficients (0 = a pure pinhole).
    """

    image_size: tuple[int, int]
    fov_deg: float
    principal_point: tuple[float, float]
    euler_deg: tuple[float, float, float]
    position: tuple[float, float, float]
    pixel_aspect: float = 1.0
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0
    k3: float = 0.0
    k4: float = 0.0
    k5: float = 0.0
    k6: float = 0.0

    def __post_init__(self) -> None:
        w, h = self.image_size
        if int(w) != w or int(h) != h or w < 2 or h < 2:
            raise CalibrationError(f"camera image_size = {self.image_size!r}: expected two integers >= 2 (W, H)")
        object.__setattr__(self, "image_size", (int(w), int(h)))
        if not (math.isfinite(self.fov_deg) and 0.0 < self.fov_deg < 180.0):
            raise CalibrationError(f"camera fov_deg = {self.fov_deg!r}: expected a number in (0, 180)")
        object.__setattr__(self, "fov_deg", float(self.fov_deg))
        object.__setattr__(self, "principal_point", _finite_tuple("principal_point", self.principal_point, 2))
        object.__setattr__(self, "euler_deg", _finite_tuple("euler_deg", self.euler_deg, 3))
        object.__setattr__(self, "position", _finite_tuple("position", self.position, 3))
        aspect = self.pixel_aspect
        if not (math.isfinite(aspect) and MIN_PIXEL_ASPECT <= aspect <= MAX_PIXEL_ASPECT):
            raise CalibrationError(
                f"camera pixel_aspect = {aspect!r}: expected fy / fx in [{MIN_PIXEL_ASPECT:g}, {MAX_PIXEL_ASPECT:g}]"
                " (1 = square pixels, 0.5 = one PAL field)"
            )
        object.__setattr__(self, "pixel_aspect", float(aspect))
        for name in pj.DISTORTION_NAMES:
            value = getattr(self, name)
            if not math.isfinite(value):
                raise CalibrationError(f"camera {name} = {value!r}: expected a finite number")
            object.__setattr__(self, name, float(value))

    # ---- derived parameters -------------------------------------------------------------------
    @property
    def focal_px(self) -> float:
        """Horizontal focal length fx in pixels (from the horizontal field of view)."""
        return pj.focal_from_fov(math.radians(self.fov_deg), self.image_size[0])

    @property
    def focal_y_px(self) -> float:
        """Vertical focal length fy = fx * pixel_aspect in pixels."""
        return self.focal_px * self.pixel_aspect

    @property
    def focal_xy_px(self) -> Array:
        """(fx, fy) in pixels (2,): normalised coordinates times this, plus the principal point, are pixels."""
        return np.array([self.focal_px, self.focal_y_px])

    @property
    def distortion(self) -> Array:
        """OpenCV's distortion vector (8,): k1, k2, p1, p2, k3, k4, k5, k6."""
        return np.array([getattr(self, name) for name in pj.DISTORTION_NAMES])

    @property
    def display_aspect(self) -> float:
        """The shape the image is seen at, width over height: W * pixel_aspect / H (4/3 for a PAL field)."""
        w, h = self.image_size
        return w * self.pixel_aspect / h

    @property
    def K(self) -> Array:  # noqa: N802 - the standard name
        """Intrinsic matrix (3, 3)."""
        fx, fy = self.focal_xy_px
        cx, cy = self.principal_point
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])

    @property
    def R(self) -> Array:  # noqa: N802 - the standard name
        """Rotation (3, 3), world to camera."""
        return pj.rotation_from_euler(np.radians(self.euler_deg))

    @property
    def t(self) -> Array:
        """Translation (3,), world to camera: ``X_c = R X + t``."""
        return np.asarray(-self.R @ np.asarray(self.position), dtype=float)

    @property
    def P(self) -> Array:  # noqa: N802 - the standard name
        """Projection matrix (3, 4) ``K [R | t]`` of the undistorted pinhole (the paper's T = P V)."""
        return np.asarray(self.K @ np.hstack([self.R, self.t[:, None]]), dtype=float)

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.distortion))

    # ---- projection ---------------------------------------------------------------------------
    def to_camera_frame(self, xyz: ArrayLike) -> Array:
        """World points (N, 3) metres -> camera-frame points (N, 3) metres."""
        pts = np.asarray(xyz, dtype=float).reshape(-1, 3)
        return np.asarray((pts - np.asarray(self.position)) @ self.R.T, dtype=float)

    def depth(self, xyz: ArrayLike) -> Array:
        """Depth along the optical axis (N,) metres; positive in front of the camera."""
        return self.to_camera_frame(xyz)[:, 2]

    def project(self, xyz: ArrayLike) -> Array:
        """World points (N, 3) metres -> pixels (N, 2), distortion included."""
        return pj.project_camera_points(
            self.to_camera_frame(xyz),
            self.focal_px,
            np.asarray(self.principal_point),
            self.distortion,
            self.pixel_aspect,
        )

    def normalised(self, uv: ArrayLike) -> Array:
        """Measured pixels (N, 2) -> undistorted normalised coordinates (N, 2): x / z, y / z of their rays."""
        pts = np.asarray(uv, dtype=float).reshape(-1, 2)
        xd = (pts - np.asarray(self.principal_point)) / self.focal_xy_px
        return pj.undistort_normalised(xd, self.distortion)

    def undistort_pixels(self, uv: ArrayLike) -> Array:
        """Measured pixels (N, 2) -> the pixels an undistorted pinhole with the same K would give."""
        pts = np.asarray(uv, dtype=float).reshape(-1, 2)
        if not self.has_distortion:
            return pts.copy()
        return np.asarray(self.normalised(pts) * self.focal_xy_px + np.asarray(self.principal_point), dtype=float)

    # ---- other representations ----------------------------------------------------------------
    @classmethod
    def from_krt(
        cls,
        K: ArrayLike,  # noqa: N803 - the standard name
        R: ArrayLike,  # noqa: N803
        t: ArrayLike,
        *,
        image_size: tuple[int, int],
        distortion: ArrayLike = (),
    ) -> Camera:
        """A camera from K (3, 3), R (3, 3, world to camera), t (3,) and OpenCV's distortion vector
        (k1, k2, p1, p2, k3, k4, k5, k6 or a leading part of it; empty = none).

        K must have no skew (to 0.1 % of fx) and fy / fx within the pixel aspects a camera has; R must
        be a rotation; otherwise the model cannot represent the camera and `CalibrationError` says so.
        """
        k = np.asarray(K, dtype=float)
        r = np.asarray(R, dtype=float)
        tv = np.asarray(t, dtype=float).reshape(-1)
        if k.shape != (3, 3) or r.shape != (3, 3) or tv.shape != (3,):
            raise CalibrationError(
                f"camera from K, R, t: shapes {k.shape}, {r.shape}, {tv.shape}: expected (3, 3), (3, 3), (3,)"
            )
        if not (np.all(np.isfinite(k)) and np.all(np.isfinite(r)) and np.all(np.isfinite(tv))):
            raise CalibrationError("camera from K, R, t: expected finite numbers")
        fx, fy, skew = k[0, 0], k[1, 1], k[0, 1]
        if not (fx > 0 and MIN_PIXEL_ASPECT * fx <= fy <= MAX_PIXEL_ASPECT * fx) or abs(skew) > _K_TOLERANCE * fx:
            raise CalibrationError(
                f"camera from K: fx = {fx:g}, fy = {fy:g}, skew = {skew:g}: the model needs fx > 0, fy / fx in "
                f"[{MIN_PIXEL_ASPECT:g}, {MAX_PIXEL_ASPECT:g}] (the pixel aspect) and no skew, to {_K_TOLERANCE:.1%} of fx"
            )
        if np.abs(k[2] - [0.0, 0.0, 1.0]).max() > 1e-9 or abs(k[1, 0]) > 1e-9:
            raise CalibrationError(
                f"camera from K: bottom row {k[2].tolist()}: expected an upper-triangular K with K[2] = [0, 0, 1]"
            )
        if np.abs(r @ r.T - np.eye(3)).max() > 1e-6 or np.linalg.det(r) < 0:
            raise CalibrationError("camera from R: expected a rotation matrix (orthonormal, det +1)")
        try:
            coefficients = pj.distortion_vector(distortion)
        except ValueError as exc:
            raise CalibrationError(f"camera {exc}") from exc
        return cls(
            image_size=image_size,
            fov_deg=math.degrees(pj.fov_from_focal(fx, int(image_size[0]))),
            principal_point=(float(k[0, 2]), float(k[1, 2])),
            euler_deg=_triple(np.degrees(pj.euler_from_rotation(r))),
            position=_triple(-r.T @ tv),
            pixel_aspect=float(fy / fx),
            **dict(zip(pj.DISTORTION_NAMES, (float(c) for c in coefficients), strict=True)),
        )

    @classmethod
    def looking_at(
        cls,
        position: ArrayLike,
        target: ArrayLike,
        *,
        up: ArrayLike = (0.0, 1.0, 0.0),
        image_size: tuple[int, int],
        fov_deg: float,
        principal_point: tuple[float, float] | None = None,
        pixel_aspect: float = 1.0,
        k1: float = 0.0,
        k2: float = 0.0,
    ) -> Camera:
        """A camera at `position` whose optical axis passes through `target`, world `up` up in its image.

        The principal point defaults to the image centre ((W - 1) / 2, (H - 1) / 2).
        """
        pos, aim, up_v = (np.asarray(v, dtype=float).reshape(3) for v in (position, target, up))
        z = aim - pos
        if np.linalg.norm(z) < 1e-12:
            raise CalibrationError("camera looking_at: position and target coincide")
        z /= np.linalg.norm(z)
        x = np.cross(-up_v, z)
        if np.linalg.norm(x) < 1e-9:
            raise CalibrationError("camera looking_at: up is parallel to the viewing direction")
        x /= np.linalg.norm(x)
        rotation = np.stack([x, np.cross(z, x), z])  # rows: the camera axes in the world (world to camera)
        w, h = image_size
        return cls(
            image_size=image_size, fov_deg=fov_deg,
            principal_point=principal_point or ((w - 1) / 2.0, (h - 1) / 2.0),
            euler_deg=_triple(np.degrees(pj.euler_from_rotation(rotation))), position=_triple(pos),
            pixel_aspect=pixel_aspect, k1=k1, k2=k2,
        )  # fmt: skip

    def opengl_view(self) -> Array:
        """World-to-eye matrix (4, 4) in OpenGL's convention (eye looks down -z, y up).

        Row-major for column vectors (``eye = view @ [x, y, z, 1]``); upload to GL transposed
        (``view.T.astype('f4').tobytes()``) because GL reads matrices column-major.
        """
        view = np.eye(4)
        view[:3, :3] = self.R
        view[:3, 3] = self.t
        return np.asarray(np.diag([1.0, -1.0, -1.0, 1.0]) @ view, dtype=float)

    def to_opencv(self) -> dict[str, Array]:
        """OpenCV's representation: ``camera_matrix`` (3, 3), ``dist_coeffs`` (k1, k2, p1, p2, k3), or all
        8 coefficients where k4, k5 or k6 is set, ``rvec`` (3,) Rodrigues vector and ``tvec`` (3,), both
        world to camera."""
        rvec = Rotation.from_matrix(self.R).as_rotvec()
        dist = self.distortion
        return {
            "camera_matrix": self.K,
            "dist_coeffs": dist if np.any(dist[5:]) else dist[:5],
            "rvec": rvec,
            "tvec": self.t,
        }

    def distortion_json(self) -> dict[str, float]:
        """CAMERA.json's ``distortion``: {k1, k2}, plus every other coefficient where any is set."""
        if not np.any(self.distortion[2:]):
            return {"k1": self.k1, "k2": self.k2}
        return {name: float(getattr(self, name)) for name in pj.DISTORTION_NAMES}

    def to_json(self) -> dict[str, Any]:
        """The model fields and their K, R, t form, as plain JSON values."""
        opencv = self.to_opencv()
        return {
            "image_size": list(self.image_size),
            "fov_deg": self.fov_deg,
            "principal_point": list(self.principal_point),
            "euler_deg": list(self.euler_deg),
            "position": list(self.position),
            "pixel_aspect": self.pixel_aspect,
            "distortion": self.distortion_json(),
            "K": self.K.tolist(),
            "R": self.R.tolist(),
            "t": self.t.tolist(),
            "opencv": {key: value.tolist() for key, value in opencv.items()},
            "conventions": (
                "metres and pixels; image origin top-left, u right, v down, (0,0) = centre of the top-left "
                "pixel; X_cam = R X_world + t, camera x right, y down, z forward; "
                "world_from_camera = Rz(rz) Ry(ry) Rx(rx); fov_deg horizontal; fy = fx * pixel_aspect; "
                "distortion is OpenCV's (k1 k2 p1 p2 k3 k4 k5 k6)"
            ),
        }
