"""A minimal EBML reader for tests: the Video fields of a Matroska file's tracks, read from its bytes.

Written from the Matroska specification (RFC 9559), independently of `authoring.export.matroska_display`,
so a test can say what a file holds without asking FFmpeg or the code under test.
"""

from __future__ import annotations

from pathlib import Path

_MASTERS = {0x18538067, 0x1654AE6B, 0xAE, 0xE0}  # Segment, Tracks, TrackEntry, Video
_FIELDS = {
    0xB0: "PixelWidth", 0xBA: "PixelHeight", 0x54B0: "DisplayWidth", 0x54BA: "DisplayHeight",
    0x54B2: "DisplayUnit", 0x53B8: "StereoMode", 0x83: "TrackType",
}  # fmt: skip


def _number(data: bytes, at: int, keep_marker: bool) -> tuple[int, int]:
    first, mask, length = data[at], 0x80, 1
    while not first & mask:
        mask >>= 1
        length += 1
    value = first if keep_marker else first & (mask - 1)
    for byte in data[at + 1 : at + length]:
        value = value << 8 | byte
    return value, at + length


def video_tracks(path: Path) -> list[dict[str, int]]:
    """One dict per video track: the PixelWidth, DisplayWidth, StereoMode, ... the file states."""
    data = path.read_bytes()
    tracks: list[dict[str, int]] = []

    def walk(at: int, end: int) -> None:
        while at < end:
            element, after = _number(data, at, True)
            size, start = _number(data, after, False)
            stop = min(end, start + size)
            if element == 0xAE:
                tracks.append({})
            if element in _MASTERS:
                walk(start, stop)
                if element == 0x1654AE6B:  # Tracks read: the clusters follow
                    return
            elif element in _FIELDS and tracks:
                tracks[-1][_FIELDS[element]] = int.from_bytes(data[start:stop], "big")
            at = stop

    walk(0, len(data))
    return [track for track in tracks if track.get("TrackType") == 1]
