"""Matroska's display size on the video tracks the project writes: each eye's shape in the file itself.

FFmpeg's Matroska muxer takes DisplayWidth and DisplayHeight from the stream's own sample aspect ratio
(`AVStream.sample_aspect_ratio`), which PyAV cannot set: what PyAV sets is the encoder's, and that
reaches only the bitstream (M-JPEG's JFIF density, H.264's VUI; FFV1 keeps none). Left alone, a file
with a StereoMode says square pixels (DisplayWidth = the eye's stored width) and any other file says
nothing (DisplayUnit "unknown"), so ffprobe and every player show a 768x288 eye of a 4:3 picture
squashed.

`set_display_aspect(path, sample_aspects)` rewrites the Video element of each video track of a
finished file, in place, as FFmpeg's muxer would with the stream's aspect set: DisplayWidth x
DisplayHeight in pixels (for a StereoMode that packs two eyes across, or down, FFmpeg's rule: one
eye's share of the display size), or the exact ratio with DisplayUnit 3 (display aspect ratio) where
the pixel size is not whole. FFmpeg leaves an EBML Void in each track entry; the Video element grows
into it, so no byte of the file moves, and the Tracks element's CRC-32 is recomputed.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

from authoring.export.errors import ExportError

__all__ = ["display_size", "set_display_aspect"]

_SEGMENT, _TRACKS, _TRACK_ENTRY, _VIDEO = 0x18538067, 0x1654AE6B, 0xAE, 0xE0
_CRC32, _VOID, _TRACK_TYPE = 0xBF, 0xEC, 0x83
_PIXEL_WIDTH, _PIXEL_HEIGHT, _STEREO_MODE = 0xB0, 0xBA, 0x53B8
_DISPLAY_WIDTH, _DISPLAY_HEIGHT, _DISPLAY_UNIT = 0x54B0, 0x54BA, 0x54B2
_DISPLAY_KEYS = frozenset({_DISPLAY_WIDTH, _DISPLAY_HEIGHT, _DISPLAY_UNIT})
_UNIT_DAR = 3
_ACROSS = frozenset({1, 8, 9, 11})  # side by side, column interleaved: the display width is one eye's
_DOWN = frozenset({2, 3, 6, 7})  # top-bottom, row interleaved: the display height is one eye's
_HEAD_BYTES = 1 << 20  # FFmpeg writes the Tracks element within the file's first kilobytes


@dataclass(frozen=True, slots=True)
class _Element:
    id: int
    start: int  # offset of the ID
    data: int  # offset of the content
    end: int


def _vint(buffer: bytes, at: int, *, marker: bool) -> tuple[int, int]:
    """An EBML variable-length integer at `at`: (value, offset after it); IDs keep their length marker."""
    if at >= len(buffer) or buffer[at] == 0:
        raise ValueError(f"no EBML number at byte {at}")
    length = 9 - buffer[at].bit_length()
    if at + length > len(buffer):
        raise ValueError(f"EBML number at byte {at} runs past the end")
    value = buffer[at] if marker else buffer[at] & (0xFF >> length)
    for byte in buffer[at + 1 : at + length]:
        value = (value << 8) | byte
    return value, at + length


def _children(buffer: bytes, start: int, end: int) -> list[_Element]:
    found = []
    while start < end:
        element_id, after_id = _vint(buffer, start, marker=True)
        size, data = _vint(buffer, after_id, marker=False)
        found.append(_Element(element_id, start, data, min(end, data + size)))
        start = data + size
    return found


def _uint(buffer: bytes, element: _Element) -> int:
    return int.from_bytes(buffer[element.data : element.end], "big")


def _size_field(size: int, length: int = 1) -> bytes:
    while size >= (1 << (7 * length)) - 1:
        length += 1
    return (size | (1 << (7 * length))).to_bytes(length, "big")


def _uint_element(element_id: int, value: int) -> bytes:
    body = value.to_bytes(max(1, (value.bit_length() + 7) // 8), "big")
    return element_id.to_bytes((element_id.bit_length() + 7) // 8, "big") + _size_field(len(body)) + body


def _void(total: int) -> bytes:
    """An EBML Void element of exactly `total` bytes (at least 2)."""
    length = 1 if total - 2 < 127 else 8
    return bytes([_VOID]) + _size_field(total - 1 - length, length) + bytes(total - 1 - length)


def display_size(width: int, height: int, sample_aspect: Fraction, stereo_mode: int) -> tuple[int, int, bool]:
    """(DisplayWidth, DisplayHeight, as a ratio) that FFmpeg reads back as `sample_aspect` for a
    `width` x `height` stored frame with Matroska StereoMode `stereo_mode` (0: none)."""
    across, down = (2 if stereo_mode in _ACROSS else 1), (2 if stereo_mode in _DOWN else 1)
    shown_width = width * sample_aspect / across
    if shown_width.denominator == 1 and height % down == 0:
        return int(shown_width), height // down, False
    ratio = shown_width / Fraction(height, down)
    return ratio.numerator, ratio.denominator, True


def _video_element(buffer: bytes, video: _Element, sample_aspect: Fraction) -> bytes:
    kept, fields = bytearray(), {}
    for child in _children(buffer, video.data, video.end):
        fields[child.id] = _uint(buffer, child) if child.id != _VOID else 0
        if child.id not in _DISPLAY_KEYS:
            kept += buffer[child.start : child.end]
    if _PIXEL_WIDTH not in fields or _PIXEL_HEIGHT not in fields:
        raise ValueError("a video track without PixelWidth and PixelHeight")
    width, height, ratio = display_size(
        fields[_PIXEL_WIDTH], fields[_PIXEL_HEIGHT], sample_aspect, fields.get(_STEREO_MODE, 0)
    )
    kept += _uint_element(_DISPLAY_WIDTH, width) + _uint_element(_DISPLAY_HEIGHT, height)
    if ratio:
        kept += _uint_element(_DISPLAY_UNIT, _UNIT_DAR)
    return bytes([_VIDEO]) + _size_field(len(kept)) + bytes(kept)


def _track_entry(buffer: bytes, entry: _Element, sample_aspect: Fraction) -> bytes:
    """The track entry with its Video element rewritten, grown into (or shrunk out of) its Void."""
    children = _children(buffer, entry.data, entry.end)
    video = next((child for child in children if child.id == _VIDEO), None)
    void = next((child for child in children if child.id == _VOID), None)
    if video is None:
        raise ValueError("a video track without a Video element")
    new_video = _video_element(buffer, video, sample_aspect)
    room = (void.end - void.start) if void is not None else 0
    left = room - (len(new_video) - (video.end - video.start))
    if left != 0 and left < 2:
        raise ValueError(f"no room for the display size ({room} bytes of Void in the track entry)")
    body = bytearray()
    for child in children:
        if child is video:
            body += new_video
        elif child is void:
            body += _void(left) if left else b""
        else:
            body += buffer[child.start : child.end]
    return buffer[entry.start : entry.data] + bytes(body)


def set_display_aspect(path: Path, sample_aspects: Sequence[Fraction]) -> None:
    """Write the display size of each video track of Matroska file `path` (in track order) from its
    stored pixels' sample aspect (shown width / height of one pixel); see the module docstring."""
    try:
        with path.open("r+b") as file:
            head = file.read(_HEAD_BYTES)
            rewritten = _rewrite(head, sample_aspects)
            file.seek(0)
            file.write(rewritten)
    except ValueError as exc:
        raise ExportError(f"writing the display size into '{path}': {exc}") from exc


def _rewrite(head: bytes, sample_aspects: Sequence[Fraction]) -> bytes:
    top = _children(head, 0, len(head))
    segment = next((element for element in top if element.id == _SEGMENT), None)
    if segment is None:
        raise ValueError("no Matroska Segment")
    level1 = _children(head, segment.data, min(segment.end, len(head)))
    tracks = next((element for element in level1 if element.id == _TRACKS), None)
    if tracks is None or tracks.end > len(head):
        raise ValueError("no Tracks element at the start of the file")
    children = _children(head, tracks.data, tracks.end)
    entries = [
        child
        for child in children
        if child.id == _TRACK_ENTRY
        and any(c.id == _TRACK_TYPE and _uint(head, c) == 1 for c in _children(head, child.data, child.end))
    ]
    if len(entries) != len(sample_aspects):
        raise ValueError(f"{len(entries)} video tracks, {len(sample_aspects)} aspects given")
    out = bytearray(head)
    for entry, sample_aspect in zip(entries, sample_aspects, strict=True):
        rewritten = _track_entry(head, entry, sample_aspect)
        out[entry.start : entry.end] = rewritten
    crc = children[0] if children and children[0].id == _CRC32 else None
    if crc is not None:
        if int.from_bytes(head[crc.data : crc.end], "little") != zlib.crc32(head[crc.end : tracks.end]):
            raise ValueError("the Tracks element's CRC-32 does not match its content")
        out[crc.data : crc.end] = zlib.crc32(out[crc.end : tracks.end]).to_bytes(4, "little")
    return bytes(out)
