"""Image features on the whole hand, tracked from one frame to the next and attached to skin vertices.

In each eye, corners (`cv2.goodFeaturesToTrack`) inside the hand's mask of the frame before (eroded, so
that none sits on the silhouette, where the background moves), tracked into the frame by pyramidal
Lucas-Kanade (`authoring.tracking.lk`) and kept where tracking back lands within `FB_MAX_PX` of the
start. Each is attached to the
visible skin vertex nearest it in the fit of the frame before (visible: within `VISIBLE_M` of the nearest
depth among the vertices that project into the same `CELL_PX` cell), and becomes a target for that
vertex: where the vertex should project in the frame so that it moved as the feature did.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from authoring.geometry.camera import Camera
from authoring.tracking.handfit.observe import EyeView
from authoring.tracking.lk import track_points

__all__ = ["feature_targets"]

Array = NDArray[np.float64]
MAX_FEATURES = 120
FB_MAX_PX = 0.5
CELL_PX = 3.0
VISIBLE_M = 0.004
ATTACH_PX = 2.0


def _visible(uv: Array, depth: Array) -> NDArray[np.bool_]:
    cells = np.floor(uv / CELL_PX).astype(np.int64)
    key = cells[:, 0] * 100003 + cells[:, 1]
    order = np.lexsort((depth, key))
    first = np.ones(len(key), dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    nearest = np.maximum.accumulate(np.where(first, np.arange(len(key)), 0))  # index of each cell's front
    front = np.empty(len(key))
    front[order] = depth[order][nearest]
    return np.asarray(depth <= front + VISIBLE_M)


def _tracked(before: EyeView, after: EyeView) -> tuple[Array, Array]:
    region = cv2.erode(before.mask.astype(np.uint8), np.ones((7, 7), np.uint8))
    corners = cv2.goodFeaturesToTrack(before.gray, MAX_FEATURES, 0.01, 4, mask=region, blockSize=5)
    if corners is None:
        return np.zeros((0, 2)), np.zeros((0, 2))
    start = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    end, ok, fb_px = track_points(before.gray, after.gray, start)
    good = ok & (fb_px < FB_MAX_PX)
    return start[good], end[good]


def feature_targets(before: EyeView, after: EyeView, camera: Camera, dense_m: Array) -> tuple[NDArray[np.int64], Array]:
    """`(K,)` skin vertex indices and `(K, 2)` pixels where they should project in `after`.

    `dense_m` `(V, 3)`: every skin vertex in the fit of the frame of `before`.
    """
    start, end = _tracked(before, after)
    if len(start) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 2))
    uv = camera.project(dense_m)
    seen = np.flatnonzero(_visible(uv, camera.depth(dense_m)))
    distance, nearest = cKDTree(uv[seen]).query(start)
    keep = distance < ATTACH_PX
    vertices = seen[nearest[keep]]
    return vertices.astype(np.int64), end[keep] + (uv[vertices] - start[keep])
