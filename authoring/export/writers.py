"""The media side of `write_stimulus`: eye frames in lockstep -> Matroska streams or PNG folders.

`eye_pairs` checks the frames as they arrive; `write_video` encodes one of the video layouts (one
file with streams titled left/right, two files, or one stream of composed frames tagged with its
Matroska StereoMode), with each eye's shape in the file (the streams' sample aspect and Matroska's
display size, `matroska_display`); `write_images` writes one PNG per frame per eye. Both write into the staged
(temporary) paths they are given and return the frame count and the per-eye size.
"""

from __future__ import annotations

import contextlib
import logging
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
import numpy.typing as npt

from authoring.export.encode import Encoding, VideoTrack
from authoring.export.errors import ExportError
from authoring.export.layouts import compose, matroska_stereo_mode
from authoring.export.matroska_display import set_display_aspect
from protocol.stimulus import Layout, stored_frame_size

__all__ = ["Job", "eye_pairs", "write_images", "write_video"]

log = logging.getLogger(__name__)

Frame = npt.NDArray[np.uint8]
PROGRESS_EVERY = 250
_END = object()


@dataclass(frozen=True, slots=True, kw_only=True)
class Job:
    """One stimulus to write: what `write_stimulus` resolved from its arguments."""

    stimulus_id: str
    layout: Layout
    rate: Fraction
    display_aspect: Fraction | None
    encoding: Encoding
    swap_eyes: bool


def eye_pairs(left: Iterable[Frame], right: Iterable[Frame], stimulus_id: str) -> Iterator[tuple[Frame, Frame]]:
    """The eyes' frames in lockstep, each checked: (H, W, 3) uint8, one size for all, equal counts."""
    lefts, rights = iter(left), iter(right)
    shape: tuple[int, ...] | None = None
    index = 0
    while True:
        pair = (next(lefts, _END), next(rights, _END))
        if pair[0] is _END and pair[1] is _END:
            if index == 0:
                raise ExportError(f"stimulus {stimulus_id!r}: no frames: expected at least one frame per eye")
            return
        checked: list[Frame] = []
        for eye, frame in zip(("left", "right"), pair, strict=True):
            if frame is _END:
                raise ExportError(
                    f"stimulus {stimulus_id!r}: the {eye} eye ended after {index} frames while the other eye "
                    "has more: expected the same number of frames per eye"
                )
            if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
                got = f"{frame.shape} {frame.dtype}" if isinstance(frame, np.ndarray) else type(frame).__name__
                raise ExportError(
                    f"stimulus {stimulus_id!r}: {eye} frame {index} is {got}: expected (H, W, 3) uint8 RGB"
                )
            if shape is not None and frame.shape != shape:
                raise ExportError(
                    f"stimulus {stimulus_id!r}: {eye} frame {index} has shape {frame.shape}: expected {shape} like frame 0"
                )
            shape = frame.shape
            checked.append(frame)
        yield checked[0], checked[1]
        index += 1
        if index % PROGRESS_EVERY == 0:
            log.info("stimulus %r: %d frames per eye encoded", stimulus_id, index)


def write_video(
    job: Job, staged: Mapping[str, Path], pairs: Iterator[tuple[Frame, Frame]]
) -> tuple[int, tuple[int, int]]:
    """Encode the pairs into the staged Matroska file(s): media key ("file", "left", "right") -> path.

    FFmpeg's refusals of the file system (read-only, full) come without the file's name: they are raised
    again as OSError naming the staged file (the first, where there are two in one folder)."""
    try:
        return _write_video(job, staged, pairs)
    except av.error.OSError as exc:
        if exc.filename is not None:
            raise
        raise OSError(exc.errno, exc.strerror, str(next(iter(staged.values())))) from exc


def _write_video(
    job: Job, staged: Mapping[str, Path], pairs: Iterator[tuple[Frame, Frame]]
) -> tuple[int, tuple[int, int]]:
    count, eye_size = 0, (0, 0)
    with contextlib.ExitStack() as stack:
        containers = {
            key: stack.enter_context(av.open(str(path), "w", format="matroska")) for key, path in staged.items()
        }
        for container in containers.values():
            container.metadata["title"] = job.stimulus_id
        tracks: dict[str, VideoTrack] = {}
        for left, right in pairs:
            if not tracks:  # the streams can only be made once the frame size is known
                eye_size = (left.shape[1], left.shape[0])
                tracks = _open_tracks(job, containers, eye_size)
            if job.layout.kind == "separate":
                tracks["left"].write(left)
                tracks["right"].write(right)
            else:
                for stored in compose(job.layout, left, right):
                    tracks["frames"].write(stored)
            count += 1
        for track in tracks.values():
            track.flush()
    if count:
        sample_aspect = _sample_aspect(job, eye_size)
        for key, path in staged.items():
            set_display_aspect(path, [sample_aspect] * (2 if key == "file" and job.layout.kind == "separate" else 1))
    return count, eye_size


def _sample_aspect(job: Job, eye_size: tuple[int, int]) -> Fraction:
    """The stored pixels' shape: what makes one eye `job.display_aspect` wide (square without one)."""
    square = Fraction(*eye_size)
    sample_aspect = (job.display_aspect or square) / square
    if job.layout.kind == "row-interleaved":
        sample_aspect *= 2  # the interleaved frame shows one eye's picture with twice the rows
    return sample_aspect


def _open_tracks(
    job: Job, containers: Mapping[str, av.container.OutputContainer], eye_size: tuple[int, int]
) -> dict[str, VideoTrack]:
    sample_aspect = _sample_aspect(job, eye_size)
    if job.layout.kind == "separate":
        return {
            eye: VideoTrack(
                containers.get("file") or containers[eye],
                encoding=job.encoding,
                rate=job.rate,
                size=eye_size,
                sample_aspect=sample_aspect,
                metadata={"title": eye},
            )
            for eye in ("left", "right")
        }
    if job.layout.kind == "row-interleaved":
        if job.encoding.pix_fmt in ("yuvj420p", "yuv420p"):
            log.warning(
                "stimulus %r: row-interleaved in %s: 4:2:0 chroma mixes the eyes' colours; ffv1 yuv444p keeps them apart",
                job.stimulus_id,
                job.encoding.pix_fmt,
            )
    mode = matroska_stereo_mode(job.layout, job.swap_eyes)
    track = VideoTrack(
        containers["file"],
        encoding=job.encoding,
        rate=job.rate * 2 if job.layout.kind == "frame-sequential" else job.rate,
        size=stored_frame_size(job.layout, eye_size),
        sample_aspect=sample_aspect,
        metadata={"stereo_mode": mode} if mode else {},
    )
    return {"frames": track}


def write_images(
    job: Job, staged: Mapping[str, Path], pairs: Iterator[tuple[Frame, Frame]]
) -> tuple[int, tuple[int, int]]:
    """One PNG per frame per eye into the staged folders, named 000000.png, 000001.png, ..."""
    count, eye_size = 0, (0, 0)
    for left, right in pairs:
        eye_size = (left.shape[1], left.shape[0])
        for eye, frame in (("left", left), ("right", right)):
            path = staged[eye] / f"{count:06d}.png"
            if not cv2.imwrite(str(path), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR)):
                raise ExportError(f"stimulus {job.stimulus_id!r}: OpenCV could not write '{path}'")
        count += 1
    return count, eye_size
