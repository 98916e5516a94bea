"""A small scene for the hand-fit tests: the default right hand at known poses, rasterised through two
small cameras (a half-size copy of the render example's) over a textured plate, with numpy and OpenCV
only (no GL): the hand's faces filled far to near in a skin colour shaded by their normals."""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from authoring.geometry.camera import Camera
from authoring.model.library import load_model
from authoring.model.model import Model
from authoring.model.rotations import rigid_transform
from authoring.render.example import synthetic_grasp
from authoring.tracking.handfit import HandSurface, RootPose

SIZE = (384, 144)
SKIN = np.array([225.0, 180.0, 150.0])


def cameras() -> tuple[Camera, Camera]:
    target = np.array([0.03, 0.05, 0.0])
    return tuple(Camera.looking_at((side * 0.06, 0.16, 0.8), target, image_size=SIZE, fov_deg=38.0,
                                   principal_point=pp) for side, pp in ((-1.0, (190.0, 70.0)), (1.0, (193.5, 73.0))))  # type: ignore[return-value]  # fmt: skip


def plate(seed: int = 0) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """A blurred random texture per eye (blue-grey, unlike skin)."""
    rng = np.random.default_rng(seed)
    eyes = []
    for _ in range(2):
        noise = cv2.GaussianBlur(rng.uniform(0, 255, (SIZE[1], SIZE[0], 3)).astype(np.float32), (0, 0), 3.0)
        eyes.append(np.clip(0.3 * noise + np.array([40.0, 60.0, 110.0]), 0, 255).astype(np.uint8))
    return eyes[0], eyes[1]


def grasp_poses(model: Model, frames: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The example grasp's DOFs `(F, D)` and world_from_model `(F, 4, 4)`."""
    samples = synthetic_grasp(frames=frames).frames(model)
    return samples.dofs_rad, rigid_transform(samples.positions_m, samples.quaternions_wxyz)


def rasterise(model: Model, dofs: NDArray[np.float64], root: NDArray[np.float64], cams: tuple[Camera, Camera],
              background: tuple[NDArray[np.uint8], NDArray[np.uint8]]) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:  # fmt: skip
    """Both eyes of the hand at one pose over `background`."""
    surface = HandSurface(model)
    points, normals = surface.dense(surface.vector(dofs), RootPose.from_matrix(root), dofs)
    faces = next(n.mesh.faces for n in model.graph.nodes if n.mesh is not None and n.mesh.skin is not None)
    out = []
    for cam, back in zip(cams, background, strict=True):
        image = back.copy()
        uv = cam.project(points)
        depth = cam.depth(points)[faces].mean(axis=1)
        light = np.clip(0.35 + 0.65 * np.abs(normals[faces].mean(axis=1) @ np.array([0.3, 0.8, 0.5])), 0, 1)
        for f in np.argsort(-depth):
            colour = tuple(float(c) for c in SKIN * light[f])
            cv2.fillConvexPoly(image, np.round(uv[faces[f]] * 16).astype(np.int32), colour, cv2.LINE_AA, shift=4)
        out.append(image)
    return out[0], out[1]


def hand() -> Model:
    return load_model("hand-right")
