"""Propagate a feature's mark to neighbouring frames by optical flow, flagging what it cannot trust.

From a frame where the feature is marked, each step tracks the mark in each marked eye to the next
frame (forward or backward in time) with pyramidal Lucas-Kanade (`authoring.tracking.lk`) and checks:

1. LK found the point both ways and it stays inside the image;
2. the forward-backward error is at most ``fb_max_px``;
3. with both eyes and both cameras: the right point lies within ``epipolar_max_px`` of the left
   point's epipolar line (a left and a right track that drifted apart cannot be the same 3D point).

Every propagated mark is recorded with ``source="lk"``; one that fails a check is kept with
``trusted=False`` and a note saying which check and by how much, and propagation stops there (by
default), since every later frame would inherit the error. Untrusted marks are visible to the user
and ignored by triangulation until confirmed or re-clicked.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from authoring.errors import TrackingError
from authoring.geometry.camera import Camera
from authoring.geometry.epipolar import epipolar_distance
from authoring.tracking import lk
from authoring.tracking.frames import GrayFrameSource
from authoring.tracking.marks import EYES, Eye, Mark

__all__ = ["PointTracker", "PropagationOptions", "propagate_mark"]

logger = logging.getLogger(__name__)

# (prev, next, uv (N, 2)) -> (uv (N, 2), ok (N,), forward-backward error px (N,))
PointTracker = Callable[
    [NDArray[np.uint8], NDArray[np.uint8], NDArray[np.float64]],
    tuple[NDArray[np.float64], NDArray[np.bool_], NDArray[np.float64]],
]


@dataclass(frozen=True, slots=True, kw_only=True)
class PropagationOptions:
    """Thresholds of the checks; ``stop_at_untrusted`` ends propagation at the first flagged frame."""

    fb_max_px: float = 1.0
    epipolar_max_px: float = 2.0
    stop_at_untrusted: bool = True

    def __post_init__(self) -> None:
        for name in ("fb_max_px", "epipolar_max_px"):
            value = getattr(self, name)
            if not value > 0:
                raise TrackingError(f"propagation {name} = {value!r}: expected a positive number of pixels")


def _inside(uv: NDArray[np.float64], image: NDArray[np.uint8]) -> bool:
    h, w = image.shape[:2]
    return bool(-0.5 <= uv[0] <= w - 0.5 and -0.5 <= uv[1] <= h - 0.5)


def propagate_mark(
    feature: str,
    start_frame: int,
    start_uv: dict[Eye, tuple[float, float]],
    stop_frame: int,
    frames: GrayFrameSource,
    *,
    cameras: tuple[Camera, Camera] | None = None,
    options: PropagationOptions | None = None,
    tracker: PointTracker = lk.track_points,
) -> tuple[Mark, ...]:
    """Marks of ``feature`` at the frames after ``start_frame`` up to ``stop_frame`` (either direction).

    ``start_uv`` holds the start frame's pixel per marked eye (one eye or both); ``cameras`` (left,
    right) enables the epipolar check when both eyes are tracked.
    """
    opts = options or PropagationOptions()
    eyes = [eye for eye in EYES if eye in start_uv]
    if not eyes or set(start_uv) - set(EYES):
        raise TrackingError(f"propagating {feature!r}: start_uv keys {sorted(start_uv)}: expected left and/or right")
    first, last = frames.frame_range
    for name, frame in (("start", start_frame), ("stop", stop_frame)):
        if not first <= frame <= last:
            raise TrackingError(f"propagating {feature!r}: {name} frame {frame} outside the frames {first}..{last}")
    step = 1 if stop_frame >= start_frame else -1
    current = {eye: np.asarray(start_uv[eye], dtype=float) for eye in eyes}
    images = {eye: frames.gray(start_frame, eye) for eye in eyes}
    out: list[Mark] = []
    for frame in range(start_frame + step, stop_frame + step, step):
        nxt = {eye: frames.gray(frame, eye) for eye in eyes}
        tracked: dict[Eye, NDArray[np.float64]] = {}
        notes: dict[Eye, str] = {}
        for eye in eyes:
            uv, ok, fb = tracker(images[eye], nxt[eye], current[eye][None, :])
            lost = not (ok[0] and np.all(np.isfinite(uv[0])))
            tracked[eye] = current[eye] if lost else uv[0]
            if lost:
                notes[eye] = "optical flow lost the point"
            elif not _inside(uv[0], nxt[eye]):
                notes[eye] = f"tracked point {np.round(uv[0], 2).tolist()} left the image"
            elif fb[0] > opts.fb_max_px:
                notes[eye] = f"forward-backward error {fb[0]:.2f} px > {opts.fb_max_px:g} px"
        if len(eyes) == 2 and cameras is not None and not notes:
            dist = float(epipolar_distance(cameras[0], cameras[1], tracked["left"], tracked["right"])[0])
            if dist > opts.epipolar_max_px:
                notes["left"] = notes["right"] = f"epipolar distance {dist:.2f} px > {opts.epipolar_max_px:g} px"
        trusted = not notes
        for eye in eyes:
            note = notes.get(eye) or next(iter(notes.values()), "")
            if note and eye not in notes:
                note = f"other eye untrusted: {note}"
            out.append(
                Mark(
                    feature=feature,
                    frame=frame,
                    eye=eye,
                    uv=(float(tracked[eye][0]), float(tracked[eye][1])),
                    source="lk",
                    trusted=trusted,
                    note=note,
                )
            )
        if not trusted:
            logger.info("propagating %s: frame %d untrusted (%s)", feature, frame, "; ".join(notes.values()))
            if opts.stop_at_untrusted:
                break
        current, images = tracked, nxt
    return tuple(out)
