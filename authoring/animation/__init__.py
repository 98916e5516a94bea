"""Key-framed animation: DOF and root tracks, interpolation, editing, JSON and glTF I/O.

`tracks` (Track, RootTrack, Animation), `interpolate` (step, linear, Catmull-Rom, Kochanek-Bartels;
slerp, squad), `ik_keyframes` (joint keys from feature trajectories by IK), `retarget` (by DOF name),
`warp` (time warps, motion warps), `io` (JSON), `gltf_anim` (glTF animation export), `gltf_cameras`
(the calibrated cameras in it), `pose_animations` (rest to fist).
"""

from authoring.animation.io import load_animation, save_animation
from authoring.animation.tracks import Animation, PoseSamples, RootTrack, Track

__all__ = ["Animation", "PoseSamples", "RootTrack", "Track", "load_animation", "save_animation"]
