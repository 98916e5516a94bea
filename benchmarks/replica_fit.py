"""The replica benchmark's new method: the whole hand fitted to both eyes of the take, frame by frame
(`authoring.tracking.handfit`, the code `authoring track` runs), with the same clicks and root keys as
the fingertip splines get; the fit reduced to keys within `TOLERANCE_DEG` / `TOLERANCE_MM`."""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from authoring.animation.tracks import Animation, RootTrack  # noqa: E402
from authoring.geometry.camera import Camera  # noqa: E402
from authoring.media import open_movie  # noqa: E402
from authoring.model.model import Model  # noqa: E402
from authoring.model.rotations import rigid_transform  # noqa: E402
from authoring.tracking import EYES, MarkSet  # noqa: E402
from authoring.tracking.handfit import (  # noqa: E402
    Anchor,
    HandSurface,
    Keyframe,
    RootPose,
    TakeViews,
    fits_to_animation,
    start_dofs,
    track_hand,
)  # fmt: skip
from protocol.util.progress import Progress  # noqa: E402

TOLERANCE_DEG, TOLERANCE_MM = 0.5, 0.5


def _pairs(folder: Path, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
    movie = open_movie(name, catalog=folder / "stimuli")
    try:
        return [(np.asarray(a), np.asarray(b)) for a, b in movie.pairs()]
    finally:
        movie.close()


def fit_replica(folder: Path, model: Model, cams: tuple[Camera, Camera], marks: MarkSet,
                root_keys: RootTrack, fps: float) -> tuple[Animation, dict[str, Any]]:  # fmt: skip
    """The fitted replica and its figures: seconds per frame of fitting, unsure frames, a stop's line.

    `marks`: feature tip<t> is the model's tip t; clicked marks at the keyframes (the root keys' frames),
    trusted Lucas-Kanade ones between them."""
    take, plate = _pairs(folder, "recording"), _pairs(folder, "plate")
    surface = HandSurface(model)
    roots = {round(t * fps): RootPose.from_matrix(rigid_transform(p, q))
             for t, p, q in zip(root_keys.times_s, root_keys.positions_m, root_keys.quaternions_wxyz, strict=True)}  # fmt: skip
    anchors: dict[int, list[Anchor]] = {}
    for m in marks.marks:
        if m.trusted:
            anchors.setdefault(m.frame, []).append(Anchor(tip=int(m.feature[3:]), eye=EYES.index(m.eye), uv=m.uv,
                                                          propagated=m.source == "lk"))  # fmt: skip
    keyframes = [Keyframe(frame=f, anchors=tuple(a), root=roots.get(f)) for f, a in sorted(anchors.items())]
    first, start_root = keyframes[0], keyframes[0].root or RootPose.from_matrix(np.eye(4))
    dofs = start_dofs(surface, cams, first, start_root)
    frames = range(len(take))
    with Progress(2 * len(take) - 1, label="fitting the hand", unit="fits") as bar:
        started = time.perf_counter()
        track = track_hand(surface, cams, TakeViews(take, plate), frames, dofs, start_root, keyframes, tick=bar.update)
        seconds = time.perf_counter() - started
    replica = fits_to_animation(model, track.fits, fps=fps, tolerance_rad=math.radians(TOLERANCE_DEG),
                                tolerance_m=TOLERANCE_MM * 1e-3)  # fmt: skip
    keys = sum(len(t.times_s) for t in replica.dofs.values())
    return replica, {
        "fit_s_per_frame": round(seconds / len(take), 3), "unsure_frames": sum(f.unsure for f in track.fits),
        "fit_stopped": track.error, "dof_keys_per_track": round(keys / len(replica.dofs), 1),
    }  # fmt: skip
