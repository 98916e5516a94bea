"""Animations between the named poses of `authoring.model.poses`: `fist_animation(model, frames)` goes
from rest to fist with a smoothstep in time (for looks and tests)."""

from __future__ import annotations

import numpy as np

from authoring.animation.tracks import Animation, Track
from authoring.model.model import Model
from authoring.model.poses import pose_dofs

__all__ = ["fist_animation"]


def fist_animation(model: Model, frames: int = 25, fps: float = 50.0) -> Animation:
    """Rest to fist over `frames` frames (smoothstep easing), for `model`'s DOFs."""
    rest, fist = pose_dofs(model, "rest"), pose_dofs(model, "fist")
    t = np.linspace(0.0, 1.0, frames)
    ease = t * t * (3.0 - 2.0 * t)
    times = t * (frames - 1) / fps
    tracks = {
        d.name: Track(times_s=times, values_rad=rest[k] + ease * (fist[k] - rest[k]), interpolation="linear")
        for k, d in enumerate(model.dofs.dofs)
    }
    return Animation(model=model.name, fps=fps, frame_count=frames, dofs=tracks)
