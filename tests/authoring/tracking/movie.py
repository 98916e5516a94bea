"""A synthetic stereo movie for the tracking tests (not a test module).

A fingertip-like 3D point moves along a smooth curve in front of the rig of
`tests.authoring.geometry.synthetic`; each eye's image is a fixed random texture translated so that
the texture point first under the feature follows the feature's projection (a pure translation per
frame, so Lucas-Kanade can follow it to a small fraction of a pixel).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from authoring.geometry.camera import Camera
from authoring.tracking.marks import Eye
from tests.authoring.geometry.synthetic import IMAGE_SIZE, rig


def trajectory(frames: NDArray[np.float64]) -> NDArray[np.float64]:
    """The feature's true position (K, 3) metres at ``frames`` (K,)."""
    t = np.asarray(frames, dtype=float) / 50.0
    return np.column_stack([0.05 * np.sin(2.0 * t), 0.03 * t - 0.02, 0.04 * np.cos(1.5 * t) - 0.04])


def texture(seed: int) -> NDArray[np.uint8]:
    rng = np.random.default_rng(seed)
    w, h = IMAGE_SIZE
    noise = cv2.GaussianBlur(rng.uniform(0, 255, (h, w)).astype(np.float32), (0, 0), 2.0)
    noise = (noise - noise.min()) / (noise.max() - noise.min()) * 255.0
    return np.asarray(noise, dtype=np.uint8)


class SyntheticMovie:
    """Frames 0..n-1 of both eyes; ``jumps`` adds an extra image shift (px) to one eye from a frame on;
    ``occlude`` hides the feature behind another textured patch in one eye at one frame."""

    def __init__(
        self,
        n_frames: int = 12,
        jumps: dict[tuple[Eye, int], tuple[float, float]] | None = None,
        occlude: tuple[Eye, int] | None = None,
    ) -> None:
        self.cameras: tuple[Camera, Camera] = rig(0)
        self.n_frames = n_frames
        self._jumps = jumps or {}
        self._occlude = occlude
        self._textures = {"left": texture(1), "right": texture(2)}
        xyz = trajectory(np.arange(n_frames, dtype=float))
        self.uv = {"left": self.cameras[0].project(xyz), "right": self.cameras[1].project(xyz)}

    @property
    def frame_range(self) -> tuple[int, int]:
        return 0, self.n_frames - 1

    def shift(self, frame: int, eye: Eye) -> NDArray[np.float64]:
        extra = sum((np.array(d) for (e, f), d in self._jumps.items() if e == eye and frame >= f), np.zeros(2))
        return np.asarray(self.uv[eye][frame] - self.uv[eye][0] + extra, dtype=float)

    def true_uv(self, frame: int, eye: Eye) -> NDArray[np.float64]:
        return np.asarray(self.uv[eye][0] + self.shift(frame, eye), dtype=float)

    def gray(self, frame: int, eye: Eye) -> NDArray[np.uint8]:
        dx, dy = self.shift(frame, eye)
        w, h = IMAGE_SIZE
        image = cv2.warpAffine(
            self._textures[eye],
            np.array([[1.0, 0.0, dx], [0.0, 1.0, dy]]),
            (w, h),
            flags=cv2.INTER_CUBIC,
            borderMode=cv2.BORDER_REFLECT,
        )
        if self._occlude == (eye, frame):
            # Another textured object, 121 px square, passes in front of the feature.
            u, v = np.round(self.true_uv(frame, eye)).astype(int)
            image[v - 60 : v + 61, u - 60 : u + 61] = texture(3)[:121, :121]
        return np.asarray(image, dtype=np.uint8)
