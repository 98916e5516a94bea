"""Whether a foreign movie's stream is whole, for `authoring.media.reader`'s probe (catalog add):
what its file says it holds, and the refusal of a stream cut short or holding a corrupt packet.

    declared = declared_frames(container, stream)   # (count, where the file says it) or None
    check_whole(source, where, declared, packets, corrupt)   # MovieError naming where the file ends

The count is the header's (AVI, MP4), else the duration (Matroska's DURATION tag, the stream's or the
file's) times the rate; a damaged packet is named by its frame, before any frame-rate judgement.
"""

from __future__ import annotations

from fractions import Fraction

import av

from authoring.errors import MovieError
from protocol.stimulus import StreamSource

__all__ = ["check_whole", "declared_frames"]


def declared_frames(container: av.container.InputContainer, stream: av.VideoStream) -> tuple[int, str] | None:
    """The frames `stream` should hold by what its file says, and where it says it: the header's count
    (AVI, MP4), else its duration (Matroska's DURATION tag, the stream's or the file's) times its rate;
    None when the file says neither."""
    if stream.frames:
        return int(stream.frames), "its header"
    rate = stream.average_rate or stream.guessed_rate
    if not rate:
        return None
    tag = next((str(v) for k, v in stream.metadata.items() if k.upper().startswith("DURATION")), None)
    if tag is not None:
        hours, _, rest = tag.partition(":")
        minutes, _, seconds = rest.partition(":")
        try:
            duration = (int(hours) * 60 + int(minutes)) * 60 + Fraction(seconds)
        except ValueError:
            duration = None
        if duration is not None:
            return round(duration * Fraction(rate)), f"its DURATION tag ({tag})"
    if container.duration and len(container.streams) == 1:
        return round(Fraction(container.duration, 1_000_000) * Fraction(rate)), "its duration"
    return None


def check_whole(source: StreamSource, where: str, declared: tuple[int, str] | None, packets: int,
                corrupt: int | None) -> None:  # fmt: skip
    """Refuse a stream cut short (fewer frames than its file says) or holding a packet FFmpeg flags corrupt."""
    said = f"{declared[1]} says {declared[0]} frames" if declared is not None else "the file does not say how many"
    stream = "its stream" if source.role == "frames" else f"its {source.role} stream"
    short = declared is not None and packets < declared[0]
    if corrupt is not None and (corrupt == packets - 1 or short):
        raise MovieError(f"{where}: '{source.path}' is truncated: {said} of its {source.role} stream, it ends inside "
                         f"frame {corrupt} (frames 0..{corrupt - 1} are whole)")  # fmt: skip
    if corrupt is not None:
        raise MovieError(f"{where}: '{source.path}' is damaged: the packet of frame {corrupt} of {stream} is corrupt "
                         "(FFmpeg flags it)")  # fmt: skip
    if declared is not None and short:
        raise MovieError(f"{where}: '{source.path}' is truncated: {said} of {stream}, it holds "
                         f"{packets} (it ends after frame {packets - 1})")  # fmt: skip
