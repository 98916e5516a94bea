"""The authoring package's exception tree.

AuthoringError
├── CalibrationError   a calibration input that cannot constrain the camera model
├── TrackingError      marks, splines or propagation settings that cannot be used
├── ModelError         an articulated model or DOF table that cannot be read or is invalid
├── AnimationError     keyframes, tracks or warps that are invalid
├── ProjectError       an authoring project file that cannot be read or written
├── CatalogError       a catalog entry whose media cannot be probed, or a catalog command's bad input
├── MovieError         a recorded stereo movie that cannot be found, read or decoded
├── RenderError        a scene file, camera or render setting that cannot be rendered
│   └── RenderStopped  a render stopped on request (`should_stop`) before its end: nothing written
├── BatchError         a batch spec that cannot be read, or a variant that cannot be built
├── AcquisitionError   a capture source that cannot be opened or read, or a recording that cannot be paired
└── ExportError        frames or settings that cannot be written as a stimulus (authoring.export.errors)
"""

from __future__ import annotations

__all__ = [
    "AcquisitionError",
    "AnimationError",
    "AuthoringError",
    "BatchError",
    "CalibrationError",
    "CatalogError",
    "ModelError",
    "MovieError",
    "ProjectError",
    "RenderError",
    "RenderStopped",
    "TrackingError",
]


class AuthoringError(Exception):
    """Base of every error raised by the authoring package."""


class CalibrationError(AuthoringError):
    """Calibration or triangulation input that cannot be used; the message says what is needed."""


class TrackingError(AuthoringError):
    """Feature marks, splines or propagation settings that are invalid, or a feature with too few marks."""


class ModelError(AuthoringError):
    """An articulated model, DOF table or pose that is invalid."""


class AnimationError(AuthoringError):
    """Keyframes, tracks, retargeting or warps that are invalid."""


class ProjectError(AuthoringError):
    """An authoring project file that cannot be read, is of an unknown version, or cannot be saved."""


class CatalogError(AuthoringError):
    """A catalog entry whose media cannot be probed, or bad input to `authoring catalog`."""


class MovieError(AuthoringError):
    """A recorded stereo movie (catalog id, manifest or foreign file) that cannot be read; names file and problem."""


class RenderError(AuthoringError):
    """A scene, its cameras or its output settings that cannot be rendered; names file, key and what is allowed."""


class RenderStopped(RenderError):
    """A render asked to stop (its `should_stop` answered True) between two pairs: `drawn` of `total`
    pairs were drawn, and nothing of it was written."""

    def __init__(self, message: str, *, drawn: int, total: int) -> None:
        super().__init__(message)
        self.drawn = drawn
        self.total = total


class BatchError(AuthoringError):
    """A batch spec that cannot be read or checked, or a variant that cannot be built; names file, entry and key."""


class AcquisitionError(AuthoringError):
    """A capture source that cannot be opened or read, or streams that cannot be paired; names the source."""
