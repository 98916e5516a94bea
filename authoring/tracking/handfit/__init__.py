"""Model-based stereo tracking of the whole hand: per frame, the root and every DOF fitted to both eyes.

- surface.py: `HandSurface`, the skinned hand's sampled vertices and tips posed from pose vectors;
- observe.py: `observe`, an eye's hand mask against the background plate and its distance transform;
- features.py: image features tracked on the whole hand and attached to skin vertices;
- fit.py: `fit_frame`, one frame's least-squares fit (silhouettes, features, marks, limits, prior);
- sequence.py: `track_hand`, forward and backward sweeps between the keyframes, blended;
- anchors.py: `keyframes_from_marks`, the project's marks of the model's tips as the fit's anchors;
- keys.py: `reduce_track` and `fits_to_animation`, the fit reduced to a few keys per track.
"""

from authoring.tracking.handfit.anchors import keyframes_from_marks, tip_of
from authoring.tracking.handfit.fit import Anchor, FitWeights, FrameFit, FrameInput, fit_frame
from authoring.tracking.handfit.keys import fits_to_animation, reduce_root, reduce_track
from authoring.tracking.handfit.observe import EyeView, TakeViews, observe
from authoring.tracking.handfit.sequence import (
    EVALUATIONS,
    KEY_EVALUATIONS,
    HandTrack,
    Keyframe,
    frame_input,
    start_dofs,
    track_hand,
)
from authoring.tracking.handfit.surface import HandSurface, RootPose

__all__ = [
    "EVALUATIONS",
    "KEY_EVALUATIONS",
    "Anchor",
    "EyeView",
    "FitWeights",
    "FrameFit",
    "FrameInput",
    "HandSurface",
    "HandTrack",
    "Keyframe",
    "RootPose",
    "TakeViews",
    "fit_frame",
    "frame_input",
    "keyframes_from_marks",
    "fits_to_animation",
    "observe",
    "reduce_root",
    "reduce_track",
    "start_dofs",
    "tip_of",
    "track_hand",
]
