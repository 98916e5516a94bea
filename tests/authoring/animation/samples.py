"""Sample animations shared by the animation tests."""

from __future__ import annotations

import math

import numpy as np

from authoring.animation.tracks import Animation, RootTrack, Track
from authoring.model.library import load_model


def grasp(frames: int = 51, fps: float = 50.0) -> Animation:
    """Fingers closing from rest to a fist and opening again, the wrist turning."""
    hand = load_model("hand-right")
    end = (frames - 1) / fps
    times = np.array([0.0, 0.4 * end, end])
    rest = hand.dofs.rest()
    fist = rest.copy()
    for name in hand.dofs.names:
        if "flexion" in name and "wrist" not in name:
            d = hand.dofs.dofs[hand.dofs.index(name)]
            fist[hand.dofs.index(name)] = d.min_rad + 0.9 * (d.max_rad - d.min_rad)
    tracks = {
        n: Track(times_s=times, values_rad=np.array([rest[j], fist[j], rest[j]])) for j, n in enumerate(hand.dofs.names)
    }
    root = RootTrack(
        times_s=times, positions_m=np.array([[0, 0, 0.5], [0.03, 0.01, 0.5], [0.06, 0, 0.5]]),
        quaternions_wxyz=np.array([[1, 0, 0, 0], [math.cos(0.3), 0, 0, math.sin(0.3)], [1, 0, 0, 0]]),
    )  # fmt: skip
    return Animation(model="hand-right", fps=fps, frame_count=frames, dofs=tracks, root=root)
