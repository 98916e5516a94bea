"""Decoding a whole stimulus in worker threads: `StereoDecoder`, a `EyeFrameSource` for the GPU upload.

One thread per stored stream (both eyes of a two-stream or two-file stimulus decode in parallel;
PyAV releases the GIL while it decodes, and SHA-256 while it hashes); single-stream layouts use one
thread with FFmpeg's own threading (`thread_type = "AUTO"`). `open_stimulus` starts the threads, so
decoding overlaps the GPU allocation. Each thread decodes its stream's frames
into their native planes, checks each frame's checksum as it comes (refusing at the first bad frame),
converts and splits them into eye frames and puts them on one bounded queue, a batch of
`BATCH_FRAMES` at a time (so that the GL thread wakes once a batch, not once a frame), so memory
stays small whatever the clip length. At the end the counts are checked: a stream that stops before
its container's declared duration is truncated; eyes that disagree, or disagree with the manifest,
are a count mismatch. A `StageProfile` passed in collects where the threads' time goes.

    decoder = open_stimulus(spec_from_manifest("grasp-01.stim.toml"))
    decoder.description                      # allocate from this
    frame = decoder.take(block=True)         # EyeFrame ... None once finished (then .finished)
"""

from __future__ import annotations

import logging
import queue
import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from fractions import Fraction

import av
import cv2
import numpy as np

from presenter.errors import StimulusError
from presenter.media.frames import EyeFrame, StimulusDescription
from presenter.media.layouts import gpu_planes
from presenter.media.probe import ProbedStimulus, StreamProbe, open_eye_stream, probe
from presenter.media.spec import StimulusSpec
from presenter.media.stages import StageClock, StageProfile
from protocol.stimulus import PIXEL_FORMATS, frame_digest, image_digest, native_planes

__all__ = ["StereoDecoder", "configure_threads", "open_stimulus"]

log = logging.getLogger(__name__)

QUEUE_FRAMES = 32  # eye frames in flight on the queue between the decoders and the upload
BATCH_FRAMES = 8  # eye frames a decoding thread hands over at once


@dataclass(frozen=True, slots=True)
class _StreamDone:
    role: str
    count: int


@dataclass(frozen=True, slots=True)
class _StreamFailed:
    error: BaseException


class _Stopped(Exception):
    """The consumer closed the decoder: the worker ends quietly."""


@dataclass(slots=True, kw_only=True, eq=False)
class _Batch:
    """One decoding thread's eye frames not queued yet, and its stage clock."""

    clock: StageClock
    frames: list[EyeFrame] = field(default_factory=list)


class StereoDecoder:
    """Decodes a probed stimulus in threads; a `EyeFrameSource` (see `presenter.media.frames`)."""

    def __init__(
        self,
        probed: ProbedStimulus,
        *,
        verify_checksums: bool = True,
        frames: range | None = None,
        profile: StageProfile | None = None,
    ) -> None:
        self.frames = _check_range(probed, frames)
        self.profile = profile
        self.probed = _only(probed, self.frames) if self.frames is not None else probed
        self.verify_checksums = verify_checksums and probed.spec.checksums is not None
        self._queue: queue.Queue[list[EyeFrame] | _StreamDone | _StreamFailed] = queue.Queue(
            maxsize=QUEUE_FRAMES // BATCH_FRAMES
        )
        self._ready: deque[EyeFrame] = deque()  # the rest of the batch `take` is handing out
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._done: dict[str, int] = {}
        self._finished = False
        self._failed: BaseException | None = None

    @property
    def description(self) -> StimulusDescription:
        return self.probed.description

    @property
    def finished(self) -> bool:
        return self._finished

    def start(self) -> None:
        """Start the decoding threads (idempotent; `take` starts them too)."""
        if self._threads or self._stop.is_set():
            return
        for stream in self.probed.streams:
            worker = _images_worker if stream.source.kind == "images" else _video_worker
            thread = threading.Thread(
                target=self._run,
                args=(worker, stream),
                name=f"decode-{self.description.stimulus_id}-{stream.source.role}",
                daemon=True,
            )
            self._threads.append(thread)
            thread.start()

    def _run(self, worker: Callable[[StereoDecoder, StreamProbe, _Batch], int], stream: StreamProbe) -> None:
        clock = StageClock(self.profile)
        batch = _Batch(clock=clock)
        try:
            count = worker(self, stream, batch)
            if batch.frames:
                self._put(batch.frames)
            self._put(_StreamDone(stream.source.role, count))
        except _Stopped:
            return
        except Exception as exc:  # forwarded to the consumer, which re-raises it: never lost in the thread
            try:
                self._put(_StreamFailed(exc))
            except _Stopped:
                return
        finally:
            clock.close()

    def _put(self, item: list[EyeFrame] | _StreamDone | _StreamFailed) -> None:
        while True:
            if self._stop.is_set():
                raise _Stopped
            try:
                self._queue.put(item, timeout=0.05)
                return
            except queue.Full:
                continue

    def emit(self, role: str, index: int, planes: tuple[np.ndarray, ...], batch: _Batch) -> None:
        """Split stored frame `index` of `role` into eye frames for `batch`, queued once it is full."""
        for eye, eye_index, eye_planes in self.probed.split.split(role, index, planes):
            batch.frames.append(EyeFrame(eye=eye, index=eye_index, planes=eye_planes))
        batch.clock.lap("convert")
        if len(batch.frames) >= BATCH_FRAMES:
            self._put(batch.frames)
            batch.frames = []
            batch.clock.lap("queue")

    def check_digest(self, role: str, index: int, digest: str) -> None:
        expected = (self.probed.spec.checksums or {}).get(role)
        if expected is not None and index < len(expected) and digest != expected[index]:
            raise StimulusError(
                f"{self.probed.spec.where}: checksum mismatch: stream {role!r} frame {index}: decoded {digest}, "
                f"the manifest lists {expected[index]}"
            )

    def take(self, *, block: bool) -> EyeFrame | None:
        if self._failed is not None:
            raise self._failed
        if self._finished or self._stop.is_set():
            return None
        self.start()
        while True:
            if self._ready:
                return self._ready.popleft()
            try:
                item = self._queue.get(block=block)
            except queue.Empty:
                return None
            if isinstance(item, list):
                self._ready.extend(item)
                continue
            if isinstance(item, _StreamFailed):
                self._failed = item.error
                self.close()
                raise item.error
            self._done[item.role] = item.count
            if len(self._done) == len(self.probed.streams):
                self._check_counts()
                self._finished = True
                return None

    def stored_range(self) -> range | None:
        """The stored frames (of every stream) to decode: all (None), or those of `frames`."""
        if self.frames is None:
            return None
        per_pair = 2 if self.probed.spec.layout.kind == "frame-sequential" else 1
        return range(self.frames.start * per_pair, self.frames.stop * per_pair)

    def _check_counts(self) -> None:
        where = self.probed.spec.where
        for stream in self.probed.streams:
            count = self._done[stream.source.role]
            if self.frames is None and stream.declared_frames is not None and count < stream.declared_frames:
                self._fail(
                    f"{where}: truncated: the {stream.source.role} stream of '{stream.source.path}' ends after "
                    f"{count} frames; its container declares {stream.declared_frames}"
                )
        counts = {stream.source.role: self._done[stream.source.role] for stream in self.probed.streams}
        if len(set(counts.values())) > 1:
            shown = ", ".join(f"{role} {count}" for role, count in counts.items())
            self._fail(f"{where}: frame count mismatch between eyes: {shown} frames")
        count = next(iter(counts.values()))
        if count != self.probed.stream_frames:
            said = self.probed.spec.origin or "the probe"
            self._fail(
                f"{where}: frame count mismatch: decoded {count} stored frames, {said} says {self.probed.stream_frames}"
            )

    def _fail(self, message: str) -> None:
        self._failed = StimulusError(message)
        raise self._failed

    def close(self) -> None:
        self._stop.set()
        self._ready.clear()
        while True:  # wake producers blocked on a full queue
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        for thread in self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout=5.0)


def _video_worker(decoder: StereoDecoder, stream: StreamProbe, batch: _Batch) -> int:
    where = decoder.probed.spec.where
    if decoder.verify_checksums and stream.pix_fmt not in PIXEL_FORMATS:
        raise StimulusError(
            f"{where}: pixel format {stream.pix_fmt!r} has no checksum definition, but the manifest lists checksums"
        )
    wanted = decoder.stored_range()
    first, stop = (0, None) if wanted is None else (wanted.start, wanted.stop)
    try:
        return _decode_stream(decoder, stream, batch, first, stop, seek=first > 0 and stream.rate is not None)
    except _SeekMissed:  # the container could not seek to a keyframe before the first frame: from the start
        return _decode_stream(decoder, stream, batch, first, stop, seek=False)


def configure_threads(video: av.VideoStream, probed: ProbedStimulus) -> None:
    """FFmpeg's threading for one of `probed`'s streams, as the decoder sets it (PyAV's defaults when
    each eye has its own thread; benchmarks decode alike to compare with the same threads)."""
    if len(probed.streams) == 1:  # one stream for both eyes: let FFmpeg use the cores
        video.thread_type = "AUTO"


class _SeekMissed(Exception):
    """A seek landed after the frame it was for."""


def _decode_stream(
    decoder: StereoDecoder, stream: StreamProbe, batch: _Batch, first: int, stop: int | None, *, seek: bool
) -> int:
    """Decode stored frames first .. stop - 1 (all from `first`) of one stream; returns how many were emitted."""
    source = stream.source
    where = decoder.probed.spec.where
    algorithm = decoder.probed.spec.checksum_algorithm
    convert = stream.decode_format != stream.pix_fmt
    clock = batch.clock
    index = emitted = 0
    container, video = open_eye_stream(source, where)
    with container:
        configure_threads(video, decoder.probed)
        rate = stream.rate or Fraction(1)
        start_pts = video.start_time or 0
        time_base = video.time_base
        seek = seek and time_base is not None  # without a time base, frames are counted from the start
        if seek and time_base is not None:
            container.seek(start_pts + int(first / rate / time_base), stream=video, backward=True, any_frame=False)
        try:
            for frame in container.decode(video):
                clock.lap("decode")
                if seek and time_base is not None and frame.pts is not None:
                    index = round((frame.pts - start_pts) * time_base * rate)
                    if emitted == 0 and index > first:
                        raise _SeekMissed
                if index < first:
                    index += 1
                    continue
                if stop is not None and index >= stop:
                    break
                if (frame.width, frame.height) != (stream.width, stream.height):
                    raise StimulusError(
                        f"{where}: size mismatch: {source.role} frame {index} is {frame.width}x{frame.height}, "
                        f"the stream started at {stream.width}x{stream.height}"
                    )
                # the stream's own planes: for the checksum, or shown as they are (a converted stream's
                # format may have neither a checksum definition nor GPU planes)
                planes = tuple(native_planes(frame)) if decoder.verify_checksums or not convert else ()
                if decoder.verify_checksums:
                    clock.lap("convert")
                    decoder.check_digest(source.role, index, frame_digest(planes, algorithm))
                    clock.lap("checksum")
                if convert:
                    planes = tuple(native_planes(frame.reformat(format=stream.decode_format)))
                decoder.emit(source.role, index - first, gpu_planes(stream.decode_format, planes), batch)
                index += 1
                emitted += 1
        except av.error.FFmpegError as exc:
            raise StimulusError(
                f"{where}: truncated or corrupt: decoding the {source.role} stream of '{source.path}' failed "
                f"at frame {index}: {exc}"
            ) from exc
    return emitted


def _check_range(probed: ProbedStimulus, frames: range | None) -> range | None:
    count = probed.description.frame_count
    if frames is None or (frames.start == 0 and frames.stop >= count and frames.step == 1):
        return None
    if frames.step != 1 or not 0 <= frames.start < frames.stop <= count:
        raise StimulusError(
            f"{probed.spec.where}: frames {frames.start}..{frames.stop - 1}: expected consecutive frames within 0..{count - 1}"
        )
    return frames


def _only(probed: ProbedStimulus, frames: range) -> ProbedStimulus:
    """The probe of a stimulus cut to `frames` (what a snapshot of a few frames allocates and expects)."""
    per_pair = 2 if probed.spec.layout.kind == "frame-sequential" else 1
    return replace(
        probed, description=replace(probed.description, frame_count=len(frames)), stream_frames=len(frames) * per_pair
    )


def _images_worker(decoder: StereoDecoder, stream: StreamProbe, batch: _Batch) -> int:
    where = decoder.probed.spec.where
    algorithm = decoder.probed.spec.checksum_algorithm
    checksums = decoder.verify_checksums
    wanted = decoder.stored_range() or range(len(stream.images))
    clock = batch.clock
    for index in wanted:
        path = stream.images[index]
        bgr = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if bgr is None:
            raise StimulusError(f"{where}: not a video: '{path}' is not an image OpenCV can read")
        if bgr.shape[:2] != (stream.height, stream.width):
            raise StimulusError(
                f"{where}: size mismatch: '{path}' is {bgr.shape[1]}x{bgr.shape[0]}, the folder started at "
                f"{stream.width}x{stream.height}"
            )
        clock.lap("decode")
        rgb = np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8)
        if checksums:
            clock.lap("convert")
            decoder.check_digest(stream.source.role, index, image_digest(rgb, algorithm))
            clock.lap("checksum")
        decoder.emit(stream.source.role, index - wanted.start, (rgb,), batch)
    return len(wanted)


def open_stimulus(
    spec: StimulusSpec,
    *,
    verify_checksums: bool = True,
    frames: range | None = None,
    profile: StageProfile | None = None,
) -> StereoDecoder:
    """Probe `spec` and start decoding it (threads run ahead of the upload by at most a short queue).

    `verify_checksums=False` skips the manifest's frame checksums (counts are always checked). `frames`
    decodes only those frames (seeking to the keyframe before the first), delivered as frames 0, 1, ...
    of a stimulus that long: what a snapshot of one frame needs, in about the time of one frame.
    `profile` collects where the decoding threads' time goes (`presenter.media.stages`).
    """
    decoder = StereoDecoder(probe(spec), verify_checksums=verify_checksums, frames=frames, profile=profile)
    decoder.start()
    return decoder
