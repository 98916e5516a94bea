"""Where propagation reads its images: a `GrayFrameSource` protocol and an image-folder implementation.

Propagation needs grey 8-bit images of one eye at one frame. `ImageFolderSource` reads one folder of
numbered images per eye (PNG, JPEG, TIFF, BMP, sorted by name; frame k is the k-th file, from
``first_frame``) through OpenCV. A recorded stereo movie in any layout serves the same protocol:
`authoring.media.open_movie(...)` returns a `StereoMovie`, which has `frame_range` and `gray`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from authoring.errors import ProjectError
from authoring.tracking.marks import Eye

__all__ = ["IMAGE_SUFFIXES", "GrayFrameSource", "ImageFolderSource"]

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".pgm", ".ppm")


class GrayFrameSource(Protocol):
    """Grey images (H, W) uint8 by frame and eye; ``frame_range`` is (first, last) inclusive."""

    @property
    def frame_range(self) -> tuple[int, int]: ...

    def gray(self, frame: int, eye: Eye) -> NDArray[np.uint8]: ...


class ImageFolderSource:
    """Numbered images in one folder per eye."""

    def __init__(self, left_dir: str | Path, right_dir: str | Path, *, first_frame: int = 0) -> None:
        self._files: dict[str, list[Path]] = {}
        for eye, folder in (("left", Path(left_dir)), ("right", Path(right_dir))):
            if not folder.is_dir():
                raise ProjectError(f"{eye} frames folder {str(folder)!r}: not a folder")
            files = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            if not files:
                raise ProjectError(f"{eye} frames folder {str(folder)!r}: no images ({', '.join(IMAGE_SUFFIXES)})")
            self._files[eye] = files
        n_left, n_right = len(self._files["left"]), len(self._files["right"])
        if n_left != n_right:
            raise ProjectError(f"frames folders hold {n_left} left and {n_right} right images: expected the same count")
        self._first = first_frame

    @property
    def frame_range(self) -> tuple[int, int]:
        return self._first, self._first + len(self._files["left"]) - 1

    def gray(self, frame: int, eye: Eye) -> NDArray[np.uint8]:
        first, last = self.frame_range
        if not first <= frame <= last:
            raise ProjectError(f"frame {frame}: outside the image folders' frames {first}..{last}")
        path = self._files[eye][frame - first]
        image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise ProjectError(f"{eye} frame {frame}: cannot read image {str(path)!r}")
        return np.asarray(image, dtype=np.uint8)
