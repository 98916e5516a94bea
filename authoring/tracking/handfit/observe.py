"""What the fit sees of one frame: the hand's mask in each eye, by difference against a background plate.

The plate is the same view without the hand (a take, or a still, recorded before the session). A pixel
belongs to the hand where its largest channel difference from the plate is over half the largest
difference within `LOCAL_PX` of it (and over `MASK_THRESHOLD`, 0-255): the edge then falls where a
pixel is half covered, whatever the contrast of skin and background there (a fixed threshold would
widen the mask more where there is more contrast, and so bias the depth; one level for the whole
hand, such as half its median difference, loses the skin over a background of nearly its colour).
The mask is cleaned by an opening (specks of codec noise) and a closing (holes where the skin
matches the background). From it: the distance outside (pixels to its edge, 0 inside), and up to `CONTOUR_POINTS` points spread
along its outer edges with their outward normals.

A plate of another size, or of another exposure (the median grey difference over the frame beyond
`EXPOSURE_LIMIT`), and a frame where an eye sees no hand are refused with one line naming the frame.
Shapes: images `(H, W, 3)` uint8 RGB; masks `(H, W)` bool; `sample(field, uv)` takes `(N, 2)` pixels.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from authoring.errors import TrackingError

__all__ = ["EyeView", "TakeViews", "observe", "sample"]

Array = NDArray[np.float64]
Image = NDArray[np.uint8]
MASK_THRESHOLD = 16
LOCAL_PX = 2  # the neighbourhood (a square of 2 LOCAL_PX + 1) whose largest difference is a pixel's full contrast
EXPOSURE_LIMIT = 8.0
MIN_HAND_PIXELS = 50
CONTOUR_POINTS = 120


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class EyeView:
    """One eye of one frame: grey image, hand mask, outside distance (px), contour points `(M, 2)` and
    their unit normals `(M, 2)`."""

    gray: NDArray[np.uint8]
    mask: NDArray[np.bool_]
    outside_px: NDArray[np.float32]
    contour: Array
    contour_normals: Array


def _check_plate(frame: int, eye: str, image: NDArray[np.uint8], plate: NDArray[np.uint8]) -> None:
    if plate.shape != image.shape:
        raise TrackingError(
            f"frame {frame} {eye} eye: the plate is {plate.shape[1]}x{plate.shape[0]}, the recording "
            f"{image.shape[1]}x{image.shape[0]}: expected a plate of the recording's size"
        )
    offset = float(np.median(image.astype(np.int16).mean(axis=2) - plate.astype(np.int16).mean(axis=2)))
    if abs(offset) > EXPOSURE_LIMIT:
        raise TrackingError(
            f"frame {frame} {eye} eye: the plate's exposure differs (median grey difference {offset:+.1f}): "
            f"expected at most {EXPOSURE_LIMIT:g} (a plate recorded with the session's camera settings)"
        )


def _contour_points(mask: NDArray[np.uint8]) -> tuple[Array, Array]:
    """Points on the mask's edge (half a pixel out from its outermost pixels' centres), outward normals."""
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    points, normals = [], []
    for c in contours:
        p = c.reshape(-1, 2).astype(np.float64)
        tangent = np.roll(p, -2, axis=0) - np.roll(p, 2, axis=0)
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
        points.append(p)
        normals.append(normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-9))
    step = max(1, sum(len(p) for p in points) // CONTOUR_POINTS)
    point, normal = np.concatenate(points)[::step][:CONTOUR_POINTS], np.concatenate(normals)[::step][:CONTOUR_POINTS]
    height, width = mask.shape
    probe = np.round(point + 2.0 * normal).astype(np.int64)
    inward = mask[np.clip(probe[:, 1], 0, height - 1), np.clip(probe[:, 0], 0, width - 1)] > 0
    normal[inward] *= -1.0
    return point + 0.5 * normal, normal


def _hand_mask(frame: int, eye: str, diff: NDArray[np.int16]) -> NDArray[np.uint8]:
    rough = (diff > MASK_THRESHOLD).astype(np.uint8)
    if int(rough.sum()) < MIN_HAND_PIXELS:
        raise TrackingError(
            f"frame {frame} {eye} eye: the camera does not see the hand (fewer than {MIN_HAND_PIXELS} pixels "
            "differ from the plate): expected the hand in view of both cameras"
        )
    # half the local contrast against the plate: the edge where a pixel is half covered
    full = cv2.dilate(diff.astype(np.float32), np.ones((2 * LOCAL_PX + 1,) * 2, np.uint8))
    hand = (diff > MASK_THRESHOLD) & (diff > 0.5 * full)
    opened = cv2.morphologyEx(hand.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    return np.asarray(cv2.morphologyEx(opened, cv2.MORPH_CLOSE, np.ones((7, 7), np.uint8)), dtype=np.uint8)


def observe(frame: int, eye: str, image: NDArray[np.uint8], plate: NDArray[np.uint8]) -> EyeView:
    """The hand's mask and its distance transform in one eye (see the module docstring)."""
    _check_plate(frame, eye, image, plate)
    mask = _hand_mask(frame, eye, np.abs(image.astype(np.int16) - plate.astype(np.int16)).max(axis=2))
    # distances from the mask's edge, half a pixel beyond the centres of its outermost pixels
    outside = np.maximum(cv2.distanceTransform(1 - mask, cv2.DIST_L2, 5) - 0.5, 0.0).astype(np.float32)
    gray = np.asarray(cv2.cvtColor(image, cv2.COLOR_RGB2GRAY), dtype=np.uint8)
    contour, normals = _contour_points(mask)
    return EyeView(gray=gray, mask=mask.astype(bool), outside_px=outside, contour=contour, contour_normals=normals)


def sample(field: NDArray[np.float32], uv: Array) -> Array:
    """Bilinear samples of `field` `(H, W)` at `(..., 2)` pixels; outside the image, the edge value plus
    the distance beyond it."""
    height, width = field.shape
    u = np.clip(uv[..., 0], 0.0, width - 1.001)
    v = np.clip(uv[..., 1], 0.0, height - 1.001)
    beyond = np.hypot(uv[..., 0] - u, uv[..., 1] - v)
    u0, v0 = np.floor(u).astype(np.int64), np.floor(v).astype(np.int64)
    fu, fv = u - u0, v - v0
    top = field[v0, u0] * (1 - fu) + field[v0, u0 + 1] * fu
    bottom = field[v0 + 1, u0] * (1 - fu) + field[v0 + 1, u0 + 1] * fu
    return np.asarray(top * (1 - fv) + bottom * fv + beyond, dtype=np.float64)


class TakeViews:
    """`views(frame)`: both eyes' `EyeView` of a take's frame, against the plate's frame of the same
    number, or against its only frame when the plate is a still.

    `take` and `plate` are sequences of (left, right) RGB images, indexed from the take's first frame.
    """

    def __init__(
        self, take: Sequence[tuple[Image, Image]], plate: Sequence[tuple[Image, Image]], *, first: int = 0
    ) -> None:
        if len(plate) not in (1, len(take)):
            raise TrackingError(
                f"plate of {len(plate)} frames for a take of {len(take)}: expected a still (1 frame) or one per frame"
            )
        self._take, self._plate, self._first = take, plate, first

    def __call__(self, frame: int) -> tuple[EyeView, EyeView]:
        k = frame - self._first
        if not 0 <= k < len(self._take):
            raise TrackingError(
                f"frame {frame}: outside the take's frames {self._first}..{self._first + len(self._take) - 1}"
            )
        pair, plate = self._take[k], self._plate[k if len(self._plate) > 1 else 0]
        return observe(frame, "left", pair[0], plate[0]), observe(frame, "right", pair[1], plate[1])
