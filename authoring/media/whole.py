"""Whether a foreign movie's stream is whole, for `authoring.media.reader`'s probe (catalog add):
the refusal of a stream cut short or holding a corrupt packet.

    facts = probe_stream(source, count_frames=True)   # protocol.stimulus.media: the file's facts
    check_whole(source, where, facts.stated_frames, facts.packets, facts.corrupt_packet)

`stated_frames` is what the file says the stream holds (the header's count, else Matroska's DURATION
tag or the file's duration times the rate); a damaged packet is named by its frame, before any
frame-rate judgement.
"""

from __future__ import annotations

from authoring.errors import MovieError
from protocol.stimulus import StreamSource

__all__ = ["check_whole"]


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
