"""Synthetic ground truth shared by the geometry and tracking tests (not a test module).

The benchmark's rig: two 768 x 576 cameras 120 mm apart at about 0.8 m from a calibration object,
converging on it, principal points a few pixels off centre; world y up, so the cameras' image v
(down) is world -y. The object: markers on a wire-frame calibration object filling a 200 mm cube
centred near the world origin (non-planar, a realistic size), seen from the +z side.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from authoring.geometry import projection as pj
from authoring.geometry.camera import Camera

IMAGE_SIZE = (768, 576)


def look_at(
    position: NDArray[np.float64],
    target: NDArray[np.float64],
    *,
    fov_deg: float = 45.0,
    principal_point: tuple[float, float] = (386.0, 285.0),
    roll_deg: float = 0.0,
) -> Camera:
    """A camera at ``position`` looking at ``target`` with world +y up in the image."""
    z = np.asarray(target, dtype=float) - position
    z /= np.linalg.norm(z)
    x = np.cross(np.array([0.0, -1.0, 0.0]), z)
    x /= np.linalg.norm(x)
    rot = np.stack([x, np.cross(z, x), z])
    rot = pj.rotation_from_rotvec(np.array([0.0, 0.0, np.radians(roll_deg)])) @ rot
    return Camera(
        image_size=IMAGE_SIZE,
        fov_deg=fov_deg,
        principal_point=principal_point,
        euler_deg=tuple(np.degrees(pj.euler_from_rotation(rot))),
        position=tuple(position),
    )


def rig(seed: int = 0) -> tuple[Camera, Camera]:
    """The true left and right cameras of trial ``seed`` (small random pose and intrinsic changes)."""
    rng = np.random.default_rng(seed)
    centre = rng.normal(0.0, 0.01, 3)
    base = np.array([0.0, 0.05, 0.8]) + rng.normal(0.0, 0.02, 3)
    cams = []
    for side in (-1.0, 1.0):
        pos = base + np.array([side * 0.06, 0.0, 0.0])
        cams.append(
            look_at(
                pos,
                centre,
                fov_deg=float(rng.uniform(40.0, 50.0)),
                principal_point=(383.5 + rng.uniform(-8, 8), 287.5 + rng.uniform(-8, 8)),
                roll_deg=float(rng.normal(0.0, 1.0)),
            )
        )
    return cams[0], cams[1]


def box_object(n: int = 12, seed: int = 0, size_m: float = 0.2) -> NDArray[np.float64]:
    """``n`` marker positions (N, 3) metres in a cube of ``size_m`` centred on the origin."""
    rng = np.random.default_rng(seed + 1000)
    return np.asarray(rng.uniform(-size_m / 2, size_m / 2, (n, 3)), dtype=float)


def clicks(camera: Camera, xyz: NDArray[np.float64], noise_px: float, seed: int) -> NDArray[np.float64]:
    """Noisy pixel clicks (N, 2) of ``xyz`` in ``camera``."""
    rng = np.random.default_rng(seed + 2000)
    return np.asarray(camera.project(xyz) + rng.normal(0.0, noise_px, (len(xyz), 2)), dtype=float)
