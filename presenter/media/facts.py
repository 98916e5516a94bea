"""What a movie file says about its stereo layout, read with PyAV without decoding (`MovieFacts`).

The decisions (StereoMode, file-name hints, eye titles, half or full) are `protocol.stimulus.detect`'s;
this module only opens the file and collects the facts it needs.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av

from presenter.errors import StimulusError
from protocol.stimulus import MovieFacts

__all__ = ["movie_facts"]


def movie_facts(path: Path) -> MovieFacts:
    """The facts of `path` (its first video stream's StereoMode and size, every video stream's title)."""
    try:
        with av.open(str(path)) as container:
            videos = list(container.streams.video)
            if not videos:
                raise StimulusError(f"movie '{path}': not a video: it has no video stream")
            first = videos[0]
            context = first.codec_context
            return MovieFacts(
                name=path.name,
                video_titles=tuple(str(stream.metadata.get("title", "")) for stream in videos),
                stereo_mode=first.metadata.get("stereo_mode"),
                width=int(context.width or 0) or 1,
                height=int(context.height or 0) or 1,
                sample_aspect=Fraction(first.sample_aspect_ratio or 1),
            )
    except av.error.FFmpegError as exc:
        raise StimulusError(f"movie '{path}': not a video: FFmpeg cannot open it ({exc})") from exc
