"""Foreign stereo movies made by PyAV the way other tools make them (not a test module).

Every eye frame is a tagged test-pattern frame (`protocol.testpattern`), so whatever shows a movie can
be checked for the eye and the frame. Files: one stream in a Matroska StereoMode, two streams with or
without eye titles in either order, half-width side-by-side, a variable frame rate, 10-bit samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np

from authoring.export.layouts import compose
from protocol.stimulus import Layout
from protocol.testpattern import iter_stereo_frames

FRAMES = 4
EYE = (192, 144)

# StereoMode -> how its frames are stored (the layout `compose` writes, and whether the eyes are swapped)
STEREO_MODES: dict[str, tuple[Layout, bool]] = {
    "left_right": (Layout(kind="side-by-side"), False),
    "right_left": (Layout(kind="side-by-side"), True),
    "top_bottom": (Layout(kind="top-bottom"), False),
    "bottom_top": (Layout(kind="top-bottom"), True),
    "row_interleaved_lr": (Layout(kind="row-interleaved", left_rows="even"), False),
    "row_interleaved_rl": (Layout(kind="row-interleaved", left_rows="odd"), False),
    "block_lr": (Layout(kind="frame-sequential", first_eye="left"), False),
    "block_rl": (Layout(kind="frame-sequential", first_eye="right"), False),
}


def _encode(path: Path, streams: Sequence[tuple[list[np.ndarray], dict[str, str]]], *, codec: str = "mjpeg",
            pix_fmt: str = "yuvj420p", rate: int = 25) -> Path:  # fmt: skip
    """Write each (frames, metadata) as one video stream of a Matroska file."""
    with av.open(str(path), "w", format="matroska") as container:
        outs = []
        for frames, metadata in streams:
            stream = container.add_stream(codec, rate=rate)
            stream.height, stream.width = frames[0].shape[:2]
            stream.pix_fmt = pix_fmt
            for key, value in metadata.items():
                stream.metadata[key] = value
            outs.append(stream)
        for out, (frames, _) in zip(outs, streams, strict=True):
            for k, rgb in enumerate(frames):
                frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24").reformat(format=pix_fmt)
                frame.pts = k
                container.mux(out.encode(frame))
            container.mux(out.encode(None))
    return path


def eye_pairs(size: tuple[int, int] = EYE, frames: int = FRAMES) -> list[tuple[np.ndarray, np.ndarray]]:
    return list(iter_stereo_frames(frames, *size))


def stereo_mode_movie(path: Path, mode: str) -> Path:
    """One stream holding both eyes as StereoMode `mode` says (stored swapped where the mode says so)."""
    layout, swap = STEREO_MODES[mode]
    stored: list[np.ndarray] = []
    for left, right in eye_pairs():
        stored += compose(layout, right, left) if swap else compose(layout, left, right)
    rate = 50 if layout.kind == "frame-sequential" else 25
    return _encode(path, [(stored, {"stereo_mode": mode})], rate=rate)


def half_side_by_side(path: Path, *, stereo_mode: str | None = "left_right") -> Path:
    """1920x1080-like half-width side-by-side: two 320x180 eyes squeezed into one 320x180 frame."""
    stored = []
    for left, right in eye_pairs((320, 180)):
        halves = [cv2.resize(eye, (160, 180), interpolation=cv2.INTER_AREA) for eye in (left, right)]
        stored.append(np.concatenate(halves, axis=1))
    return _encode(path, [(stored, {"stereo_mode": stereo_mode} if stereo_mode else {})])


def two_streams(path: Path, titles: tuple[str, str], *, right_first: bool, size: tuple[int, int] = EYE,
                codec: str = "mjpeg", pix_fmt: str = "yuvj420p") -> Path:  # fmt: skip
    """Two streams, each one eye's frames, titled `titles` (in stream order), the right eye first if asked."""
    pairs = eye_pairs(size)
    eyes = (
        [[p[1] for p in pairs], [p[0] for p in pairs]]
        if right_first
        else [[p[0] for p in pairs], [p[1] for p in pairs]]
    )
    streams = [(frames, {"title": title} if title else {}) for frames, title in zip(eyes, titles, strict=True)]
    return _encode(path, streams, codec=codec, pix_fmt=pix_fmt)


def plain_side_by_side(path: Path) -> Path:
    """One stream of side-by-side frames without StereoMode: only a name hint or an option can say so."""
    return _encode(path, [([np.concatenate(pair, axis=1) for pair in eye_pairs()], {})])


def variable_rate(path: Path) -> Path:
    """Side-by-side frames whose intervals wander between 30 and 45 ms, as phone recordings do."""
    stored = [np.concatenate(pair, axis=1) for pair in eye_pairs(frames=8)]
    with av.open(str(path), "w", format="matroska") as container:
        stream = container.add_stream("mjpeg", rate=30)
        stream.height, stream.width = stored[0].shape[:2]
        stream.pix_fmt = "yuvj420p"
        stream.codec_context.time_base = stream.time_base = Fraction(1, 1000)
        stamp = 0
        for k, rgb in enumerate(stored):
            frame = av.VideoFrame.from_ndarray(rgb, format="rgb24").reformat(format="yuvj420p")
            frame.pts = stamp
            frame.time_base = stream.time_base
            for packet in stream.encode(frame):
                container.mux(packet)
            stamp += (30, 45, 33, 41)[k % 4]
        container.mux(stream.encode(None))
    return path
