"""Pyramidal Lucas-Kanade point tracking (OpenCV), with the forward-backward error.

The only OpenCV call of the tracking package: ``cv2.calcOpticalFlowPyrLK`` with a 21 x 21 window and
3 pyramid levels (calcOpticalFlowPyrLK's own defaults), run forward from ``prev`` to ``next`` and back again.
The forward-backward error (Kalal et al. 2010) is the distance between a point and the backward track
of its forward track: small for a point that LK followed, large where it drifted, was occluded or
jumped to a similar-looking structure.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["LK_LEVELS", "LK_WINDOW_PX", "track_points"]

LK_WINDOW_PX = 21
LK_LEVELS = 3
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)


def _flow(
    src: NDArray[np.uint8], dst: NDArray[np.uint8], pts: NDArray[np.float32]
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    out, status, _err = cv2.calcOpticalFlowPyrLK(
        src,
        dst,
        pts.reshape(-1, 1, 2),
        None,
        winSize=(LK_WINDOW_PX, LK_WINDOW_PX),
        maxLevel=LK_LEVELS,
        criteria=_CRITERIA,
    )
    return np.asarray(out, dtype=np.float32).reshape(-1, 2), np.asarray(status).reshape(-1).astype(bool)


def track_points(
    prev: NDArray[np.uint8], next_: NDArray[np.uint8], uv: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]]:
    """Track pixels (N, 2) from grey image ``prev`` to ``next_`` (H, W uint8).

    Returns the tracked pixels (N, 2), whether LK found each point both ways (N,), and the
    forward-backward error in pixels (N,; inf where LK lost the point).
    """
    pts = np.ascontiguousarray(uv, dtype=np.float32).reshape(-1, 2)
    fwd, ok_f = _flow(prev, next_, pts)
    back, ok_b = _flow(next_, prev, fwd)
    ok = ok_f & ok_b
    fb = np.where(ok, np.linalg.norm(back.astype(float) - pts, axis=1), np.inf)
    return fwd.astype(float), ok, fb
