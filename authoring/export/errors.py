"""The export error: frames or settings that cannot be written as a stimulus.

    AuthoringError (authoring.errors)
    └── ExportError   bad eye frames (shape, dtype, size, count), a bad encoding or layout choice,
                      or a target that exists when overwriting was not asked for

Problems with the manifest or catalog itself are `protocol.errors.StimulusFormatError`s.
"""

from __future__ import annotations

from authoring.errors import AuthoringError

__all__ = ["ExportError"]


class ExportError(AuthoringError):
    """A stimulus that cannot be exported; the message names the stimulus, the problem and what is allowed."""
