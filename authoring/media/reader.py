"""`open_movie`: a recorded stereo movie (catalog id, manifest or foreign file) read as RGB eye frames.

What to read is resolved as the presenter resolves it: an id in a catalog (its manifest, or the
catalog's foreign-movie entry), a `<name>.stim.toml`, a movie with its manifest beside it, or a
foreign movie with a layout. Each stored stream is decoded by PyAV in presentation order, converted to
RGB with the stimulus' colour matrix and range (the manifest's; for a foreign movie the stream's
tags, else BT.709 from 720 rows per eye up, BT.601 below), and split into eye frames by the format's
own rules (`protocol.stimulus.split`). `pairs()` decodes in a reader thread, a few pairs ahead of
the consumer, so drawing or tracking overlaps decoding. A movie given without a layout is read as its
file says (Matroska StereoMode, a hint in its name, its eye streams: `protocol.stimulus.detect`).
The files are opened and probed by the format's reader, `protocol.stimulus.media`, as the presenter's are.
"""

from __future__ import annotations

import logging
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from fractions import Fraction
from functools import partial
from pathlib import Path

import av
import cv2
import numpy as np
import numpy.typing as npt
from av.video.reformatter import ColorRange as AvColorRange
from av.video.reformatter import Colorspace

from authoring.errors import MovieError
from authoring.media.whole import check_whole
from authoring.threads import run_ahead
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    ColorMatrix,
    ColorRange,
    Eye,
    Layout,
    LayoutKind,
    RowParity,
    StimulusRef,
    StreamFacts,
    StreamSource,
    default_color_matrix,
    movie_facts,
    open_stream,
    probe_stream,
    resolve_stimulus,
    split_stored,
)

__all__ = ["MovieError", "MovieInfo", "StereoMovie", "open_movie"]

log = logging.getLogger(__name__)

Frame = npt.NDArray[np.uint8]
PREFETCH_PAIRS = 8
GRAY_CACHE_BYTES = 256 * 1024 * 1024
_AV_MATRIX = {"bt601": Colorspace.ITU601, "bt709": Colorspace.ITU709}
_AV_RANGE = {"full": AvColorRange.JPEG, "limited": AvColorRange.MPEG}


@dataclass(frozen=True, slots=True, kw_only=True)
class MovieInfo:
    """What a movie is: its layout, eye frames and how its YUV is read."""

    stimulus_id: str
    origin: str  # the catalog, manifest or file it came from, for messages and provenance
    layout: Layout
    swap_eyes: bool
    frame_count: int
    fps: Fraction
    eye_size: tuple[int, int]
    display_aspect: Fraction
    color_matrix: ColorMatrix
    color_range: ColorRange
    codec: str
    sources: tuple[StreamSource, ...]
    notes: tuple[str, ...] = ()  # how a foreign movie's layout was told
    pixel_format: str = "rgb24"  # the first stored stream's, as decoded (an image folder: rgb24)
    chroma_rows: int = 1  # stored rows that share one row of colour samples (4:2:0: 2)


def _open(source: StreamSource, where: str) -> tuple[av.container.InputContainer, av.VideoStream]:
    if not source.path.is_file():
        raise MovieError(f"{where}: no such file '{source.path}'")
    try:
        return open_stream(source)
    except StimulusFormatError as exc:
        raise MovieError(f"{where}: {exc}") from exc


def _probe(source: StreamSource, where: str, count: bool) -> StreamFacts:
    if source.kind == "video" and not source.path.is_file():
        raise MovieError(f"{where}: no such file '{source.path}'")
    try:
        facts = probe_stream(source, count_frames=count)
    except StimulusFormatError as exc:
        raise MovieError(f"{where}: {exc}") from exc
    if facts.timing is not None and facts.packets is not None and source.kind == "video":
        # a foreign movie: its packets against what the file says (a damaged packet first: a cut can make
        # the last intervals look variable; a count from the duration only holds at a constant rate), then
        # its rate, which must be constant
        stated = None if facts.timing.variable else facts.stated_frames
        check_whole(source, where, stated, facts.packets, facts.corrupt_packet)
        if facts.timing.variable:
            raise MovieError(f"{where}: {facts.timing.refusal(str(source.path), facts.rate)}")
    return facts


def _chroma_rows(pix_fmt: str) -> int:
    """How many stored rows share one row of colour samples in `pix_fmt` (4:2:0: 2; 4:2:2, 4:4:4: 1)."""
    try:
        components = av.VideoFormat(pix_fmt, 4, 4).components
    except ValueError:
        return 1
    return 4 // max(1, min(int(component.height) for component in components))


def _eye_size(layout: Layout, width: int, height: int, where: str) -> tuple[int, int]:
    if layout.kind == "side-by-side":
        if width % 2:
            raise MovieError(f"{where}: side-by-side frame {width}x{height}: the width must be even to split in halves")
        return width // 2, height
    if layout.kind in ("top-bottom", "row-interleaved"):
        if height % 2:
            raise MovieError(f"{where}: {layout.kind} frame {width}x{height}: the height must be even to split")
        return width, height // 2
    return width, height


def _info(given: StimulusRef) -> tuple[MovieInfo, tuple[StreamFacts, ...]]:
    """The movie's facts: what the manifest or catalog says, the rest probed from the media."""
    where = f"movie {given.stimulus_id!r} ({given.origin})"
    said = given.description
    probes = tuple(_probe(source, where, count=said.frame_count is None) for source in given.sources)
    first = probes[0]
    if len(probes) == 2 and (probes[1].width, probes[1].height) != (first.width, first.height):
        raise MovieError(
            f"{where}: size mismatch between eyes: left {first.width}x{first.height}, "
            f"right {probes[1].width}x{probes[1].height}"
        )
    eye_size = _eye_size(given.layout, first.width, first.height, where)
    if said.eye_size is not None and said.eye_size != eye_size:
        raise MovieError(f"{where}: the media holds {eye_size[0]}x{eye_size[1]} per eye, {given.origin} says "
                         f"{said.eye_size[0]}x{said.eye_size[1]}")  # fmt: skip
    sequential = given.layout.kind == "frame-sequential"
    frame_count = said.frame_count
    if frame_count is None:
        stored = {probe.packets or 0 for probe in probes}
        if len(stored) > 1 or not first.packets or (sequential and first.packets % 2):
            counts = ", ".join(str(probe.packets or 0) for probe in probes)
            raise MovieError(f"{where}: stored frame counts {counts} do not make whole stereo pairs")
        frame_count = first.packets // 2 if sequential else first.packets
    rate = first.rate or Fraction(25)
    fps = said.frame_rate or (rate / 2 if sequential else rate)
    # a field-multiplexed frame's fields are each shown at the whole frame's aspect (the presenter's rule)
    shown = (first.width, first.height) if given.layout.kind == "row-interleaved" else eye_size
    aspect = said.display_aspect or Fraction(*shown) * first.sample_aspect
    info = MovieInfo(
        stimulus_id=given.stimulus_id, origin=given.origin, layout=given.layout, swap_eyes=given.swap_eyes,
        frame_count=frame_count, fps=fps, eye_size=eye_size, display_aspect=aspect,
        color_matrix=said.color_matrix or default_color_matrix(first.colorspace, eye_size[1]),
        color_range=said.color_range or ("full" if first.full_range else "limited"),
        codec=given.manifest.codec if given.manifest is not None else first.codec, sources=given.sources,
        notes=given.notes, pixel_format=first.pix_fmt, chroma_rows=_chroma_rows(first.pix_fmt),
    )  # fmt: skip
    return info, probes


def open_movie(
    spec: str | Path,
    *,
    catalog: str | Path | None = None,
    layout: LayoutKind | None = None,
    right: str | Path | None = None,
    left_rows: RowParity = "even",
    first_eye: Eye = "left",
    swap_eyes: bool = False,
) -> StereoMovie:
    """The movie `spec` names: an id in `catalog`, a manifest, or a movie (foreign with `layout`).

    `right` is the right eye's file (two-file separate layout) or folder (image-folders); `left_rows`,
    `first_eye` and `swap_eyes` describe a foreign movie as a catalog entry would.
    """
    try:
        given = resolve_stimulus(spec, catalog=catalog, layout=layout, right=right, left_rows=left_rows,
                                 first_eye=first_eye, swap_eyes=swap_eyes, facts=movie_facts)  # fmt: skip
    except StimulusFormatError as exc:
        raise MovieError(str(exc)) from exc
    info, probes = _info(given)
    return StereoMovie(info, probes)


class StereoMovie:
    """An opened movie: `info`, `pairs()` (decoded ahead in a thread) and `gray()` for tracking."""

    def __init__(self, info: MovieInfo, probes: tuple[StreamFacts, ...]) -> None:
        self.info = info
        self._probes = probes
        self._gray: OrderedDict[int, tuple[Frame, Frame]] = OrderedDict()
        self._cursor: Generator[tuple[Frame, Frame], None, None] | None = None
        self._next = 0

    @property
    def where(self) -> str:
        return f"movie {self.info.stimulus_id!r} ({self.info.origin})"

    @property
    def frame_range(self) -> tuple[int, int]:
        """First and last frame, inclusive (the tracking `GrayFrameSource` protocol)."""
        return 0, self.info.frame_count - 1

    def pairs(self, start: int = 0, stop: int | None = None) -> Generator[tuple[Frame, Frame], None, None]:
        """Eye frames `start` .. `stop - 1` as (left, right) RGB (H, W, 3) uint8, decoded in a thread."""
        stop = self.info.frame_count if stop is None else stop
        if not 0 <= start <= stop <= self.info.frame_count:
            raise MovieError(f"{self.where}: frames {start}:{stop}: expected a range within 0:{self.info.frame_count}")
        return run_ahead(
            partial(self._produce, start, stop), depth=PREFETCH_PAIRS, name=f"movie-{self.info.stimulus_id}"
        )

    def _produce(self, start: int, stop: int, emit: Callable[[tuple[Frame, Frame]], bool]) -> None:
        decoded = 0
        for pair in self._decode():
            if decoded >= stop:
                return
            if decoded >= start and not emit(pair):
                return
            decoded += 1
        if decoded < stop:
            raise MovieError(f"{self.where}: truncated: {decoded} stereo pairs decoded, {stop} expected")

    def gray(self, frame: int, eye: Eye) -> Frame:
        """Frame `frame` of `eye` as a grey (H, W) uint8 image (decoded forward, recent frames cached)."""
        if not 0 <= frame < self.info.frame_count:
            raise MovieError(f"{self.where}: frame {frame}: expected 0..{self.info.frame_count - 1}")
        if frame not in self._gray:
            if self._cursor is None or frame < self._next:
                self.close()
                self._cursor, self._next = self.pairs(frame), frame
            while self._next <= frame:
                left, right = next(self._cursor)
                grays = (_gray(left), _gray(right))
                self._gray[self._next] = grays
                self._next += 1
                while len(self._gray) * 2 * grays[0].nbytes > GRAY_CACHE_BYTES:
                    self._gray.popitem(last=False)
        self._gray.move_to_end(frame)
        return self._gray[frame][0 if eye == "left" else 1]

    def close(self) -> None:
        """Stop the decoding that `gray` keeps running ahead (a later `gray` starts it again)."""
        if self._cursor is not None:
            self._cursor.close()
            self._cursor = None

    # ---- decoding ----------------------------------------------------------------------------------
    def _stream(self, source: StreamSource, probe: StreamFacts) -> Iterator[Frame]:
        """One stored stream's frames as RGB (H, W, 3) uint8, in presentation order."""
        where = self.where
        if source.kind == "images":
            for path in probe.images:
                bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
                if bgr is None or bgr.shape[:2] != (probe.height, probe.width):
                    raise MovieError(f"{where}: '{path}' is not a {probe.width}x{probe.height} image OpenCV can read")
                yield np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            return
        matrix, color_range = _AV_MATRIX[self.info.color_matrix], _AV_RANGE[self.info.color_range]
        index = 0
        container, stream = _open(source, where)
        with container:
            stream.thread_type = "AUTO"
            try:
                for frame in container.decode(stream):
                    if (frame.width, frame.height) != (probe.width, probe.height):
                        raise MovieError(f"{where}: {source.role} frame {index} is {frame.width}x{frame.height}, "
                                         f"the stream started at {probe.width}x{probe.height}")  # fmt: skip
                    rgb = frame.reformat(format="rgb24", src_colorspace=matrix, src_color_range=color_range)
                    yield np.asarray(rgb.to_ndarray(), dtype=np.uint8)
                    index += 1
            except av.error.FFmpegError as exc:
                raise MovieError(f"{where}: decoding the {source.role} stream of '{source.path}' failed at frame "
                                 f"{index}: {exc}") from exc  # fmt: skip

    def _decode(self) -> Iterator[tuple[Frame, Frame]]:
        """Every stereo pair in order: the stored streams in lockstep, split by the format's rules."""
        layout, swap = self.info.layout, self.info.swap_eyes
        streams = [self._stream(source, probe) for source, probe in zip(self.info.sources, self._probes, strict=True)]
        roles = [source.role for source in self.info.sources]
        stored_index = 0
        while True:
            eyes: dict[str, Frame] = {}
            per_pair = 2 if layout.kind == "frame-sequential" else 1
            for _ in range(per_pair):
                for role, stream in zip(roles, streams, strict=True):
                    rgb = next(stream, None)
                    if rgb is None:
                        return
                    for eye, _index, planes in split_stored(
                        layout, swap_eyes=swap, role=role, stored_index=stored_index, planes=(rgb,)
                    ):
                        eyes[eye] = planes[0]
                stored_index += 1
            yield np.ascontiguousarray(eyes["left"]), np.ascontiguousarray(eyes["right"])


def _gray(rgb: npt.NDArray[np.uint8]) -> npt.NDArray[np.uint8]:
    return np.asarray(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), dtype=np.uint8)
