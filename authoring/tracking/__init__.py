"""Feature tracking (paper section 4.2): named features marked in a few frames, triangulated, joined
by an interpolating 3D spline over time, optionally propagated between marks by optical flow.

- marks.py: `Mark` (feature, frame, eye, u, v, source, trusted) and `MarkSet`;
- features.py: `feature_points` (marks in both eyes -> 3D) and `sample_trajectory` (spline -> samples
  at any frames, reprojected into both views);
- spline.py: `FeatureSpline` and why its default is modified Akima;
- propagate.py / lk.py / frames.py: Lucas-Kanade propagation with forward-backward and epipolar checks,
  and where its images come from.
"""

from authoring.tracking.features import FeaturePoints, Trajectory, feature_points, sample_trajectory
from authoring.tracking.marks import EYES, Eye, Mark, MarkSet, MarkSource, check_feature_name
from authoring.tracking.spline import SPLINE_KINDS, FeatureSpline, SplineKind

__all__ = [
    "EYES",
    "SPLINE_KINDS",
    "Eye",
    "FeaturePoints",
    "FeatureSpline",
    "Mark",
    "MarkSet",
    "MarkSource",
    "SplineKind",
    "Trajectory",
    "check_feature_name",
    "feature_points",
    "sample_trajectory",
]
