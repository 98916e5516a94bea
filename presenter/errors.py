"""The presenter package's exception tree.

    PresenterError
    ├── RigError        a rig file that cannot be read or is invalid
    ├── StimulusError   a stimulus that cannot be loaded (missing, corrupt, wrong counts, over budget)
    ├── OutputError     an output that cannot be opened (no GL, no stereo visual, no monitor)
    ├── CalibrationError  readings, photographs or camera files a display calibration cannot use
    ├── CoreError       a command the core refuses, with its one-word code (presenter.core.errors)
    └── ServiceError    the network service cannot start or run (presenter.service.errors)

Dropped frames and late triggers are recorded and reported, never raised.
"""

from __future__ import annotations

__all__ = ["CalibrationError", "OutputError", "PresenterError", "RigError", "StimulusError"]


class PresenterError(Exception):
    """Base of every error raised by the presenter package."""


class RigError(PresenterError):
    """A rig file that cannot be read or is invalid; the message names file, section and key."""


class StimulusError(PresenterError):
    """A stimulus that cannot be loaded; the message names the file and the problem."""


class OutputError(PresenterError):
    """An output (GL context, window, stereo visual, monitor) that cannot be opened."""


class CalibrationError(PresenterError):
    """Readings, a photograph or a camera file that `presenter calibrate-display` cannot use; the message
    names the file, row or patch, the rule and what is allowed."""
