"""Stimulus export: write stereo frames as a stimulus file (any layout) with its manifest and checksums.

    write_stimulus(folder, "grasp-01", left_frames, right_frames, fps=25,
                   encoding=Encoding(codec="mjpeg"), catalog=folder)

writes `grasp-01.mkv` (two video streams titled left/right), `grasp-01.stim.toml` and a catalog entry.
`frame_planes` / `stimulus_digests` are the decode side of the frame checksum of `protocol.stimulus`.
"""

from __future__ import annotations

from authoring.export.encode import CODECS, PIXEL_FORMATS, Codec, Encoding
from authoring.export.errors import ExportError
from authoring.export.layouts import compose, matroska_stereo_mode
from authoring.export.planes import (
    frame_planes,
    image_rgb,
    pick_video_stream,
    stimulus_digests,
    stream_digests,
)
from authoring.export.stimfile import WrittenStimulus, write_stimulus

__all__ = [
    "CODECS",
    "PIXEL_FORMATS",
    "Codec",
    "Encoding",
    "ExportError",
    "WrittenStimulus",
    "compose",
    "frame_planes",
    "image_rgb",
    "matroska_stereo_mode",
    "pick_video_stream",
    "stimulus_digests",
    "stream_digests",
    "write_stimulus",
]
