"""Render a prepared scene into a catalog stimulus: draw, read back and encode, overlapping.

Three threads share the work: the recorded background (if any) is decoded by the movie reader's
thread; a render thread owns the GL context and draws each frame over its background into a short
queue; the calling thread encodes the pairs as they come (`authoring.export.write_stimulus`: two-stream
Matroska, decoded-plane checksums, manifest, catalog entry, all staged and renamed into place only
when complete). Any error in any thread stops the others and leaves nothing behind.

A render may be stopped: `should_stop` (a callable, asked by the render thread before each pair and
once more before the finished stimulus is put in place) answering True ends it with `RenderStopped`,
which says how many pairs were drawn of how many; like any error, it leaves nothing in the catalog.

The manifest's provenance names every input by content hash (scene, cameras, models, animations,
poses, textures, background), the renderer, the tool version and the scene's `[variant]` table.
"""

from __future__ import annotations

import hashlib
import itertools
import time
from collections.abc import Callable, Generator, Iterator, Mapping
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from authoring.errors import AuthoringError, RenderError, RenderStopped
from authoring.export import Encoding, WrittenStimulus, write_stimulus
from authoring.media import StereoMovie, open_movie
from authoring.render.gl import StereoRenderer, create_context
from authoring.render.job import RenderJob
from authoring.threads import run_ahead
from protocol.errors import StimulusFormatError
from protocol.stimulus import ProvenanceValue, catalog_path, read_catalog

__all__ = [
    "RenderResult", "ShouldStop", "file_sha256", "frame_range", "open_background", "render_frames", "render_stimulus",
]  # fmt: skip

Frame = NDArray[np.uint8]
QUEUE_PAIRS = 6
Progress = Callable[[int, int], None]  # (pairs done, pairs in all)
ShouldStop = Callable[[], bool]  # True: end the render between two pairs (`RenderStopped`)


@dataclass(slots=True)
class StageSeconds:
    """Where the time went (seconds, summed over frames; stages overlap in time)."""

    draw: float = 0.0
    read_back: float = 0.0
    encode: float = 0.0
    checksums: float = 0.0  # decoding the written file back for the manifest's checksums
    waiting_for_background: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class RenderResult:
    stimulus_id: str
    frames: int
    eye_size: tuple[int, int]
    fps: Fraction
    seconds: float
    bytes: int
    written: WrittenStimulus
    stages: StageSeconds = field(default_factory=StageSeconds)

    @property
    def pairs_per_second(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def summary(self) -> dict[str, object]:
        return {
            "id": self.stimulus_id, "frames": self.frames, "eye_size": list(self.eye_size),
            "fps": float(self.fps), "seconds": round(self.seconds, 3),
            "pairs_per_second": round(self.pairs_per_second, 1), "bytes": self.bytes,
            "manifest": str(self.written.manifest_path),
        }  # fmt: skip


def frame_range(job: RenderJob, text: str | None) -> tuple[int, int]:
    """`A:B` (frames A .. B - 1; either side may be left out) checked against the job's frames."""
    count = job.frame_count
    if text is None:
        return 0, count
    first, sep, last = text.partition(":")
    try:
        start = int(first) if first.strip() else 0
        stop = int(last) if last.strip() else count
    except ValueError:
        start, stop = -1, -1
    if not sep or not 0 <= start < stop <= count:
        raise RenderError(f"--frame-range {text!r}: expected A:B with 0 <= A < B <= {count} (the scene's frames)")
    return start, stop


def open_background(job: RenderJob, catalog: Path | None) -> StereoMovie | None:
    """The scene's background movie, checked against the render (eye size, frame count)."""
    output = job.scene.output
    if output.background_stimulus is None:
        return None
    where = f"scene '{job.scene.path}' [output] background_stimulus = {output.background_stimulus!r}"
    path = Path(output.background_stimulus)
    source_catalog = output.background_catalog or (catalog if not path.exists() else None)
    if not path.exists() and source_catalog is None:
        raise RenderError(
            f"{where}: no such file, and no catalog to look the id up in (set background_catalog or --catalog)"
        )
    try:
        movie = open_movie(
            output.background_stimulus, catalog=source_catalog, layout=output.background_layout,
            left_rows=output.background_left_rows,
        )  # fmt: skip
    except AuthoringError as exc:
        raise RenderError(f"{where}: {exc}") from exc
    info = movie.info
    if info.eye_size != job.eye_size:
        raise RenderError(f"{where}: its eyes are {info.eye_size[0]}x{info.eye_size[1]}, the render's "
                          f"{job.eye_size[0]}x{job.eye_size[1]}: expected the same eye size")  # fmt: skip
    if info.frame_count < job.frame_count:
        raise RenderError(f"{where}: it has {info.frame_count} frames, the scene renders {job.frame_count}: "
                          f"expected at least as many (frame k is drawn over frame k)")  # fmt: skip
    return movie


def render_frames(
    job: RenderJob,
    start: int,
    stop: int,
    *,
    background: StereoMovie | None = None,
    stages: StageSeconds | None = None,
    renderer_name: list[str] | None = None,
    should_stop: ShouldStop | None = None,
) -> Generator[tuple[Frame, Frame], None, None]:
    """The rendered pairs of frames `start` .. `stop - 1`, drawn in a render thread a few pairs ahead.

    The render thread owns its GL context from creation to release. `stages` gets the draw, read-back
    and background-wait seconds; `renderer_name` the GL renderer's name, once the context exists.
    `should_stop` is asked before each pair is drawn; True raises `RenderStopped` (in the consumer,
    after the pairs drawn before it).
    """
    stages = stages if stages is not None else StageSeconds()

    def produce(emit: Callable[[tuple[Frame, Frame]], bool]) -> None:
        ctx = create_context()
        renderer = None
        pairs = background.pairs(start, stop) if background is not None else None
        try:
            renderer = StereoRenderer(ctx, job)
            if renderer_name is not None:
                renderer_name.append(renderer.renderer_name)
            for drawn, (_, matrices) in enumerate(job.frame_matrices(start, stop)):
                if should_stop is not None and should_stop():
                    raise RenderStopped(
                        f"stopped after {drawn} of {stop - start} pairs", drawn=drawn, total=stop - start
                    )
                behind = None
                if pairs is not None:
                    waited = time.perf_counter()
                    behind = next(pairs)
                    stages.waiting_for_background += time.perf_counter() - waited
                if not emit(renderer.render(matrices, behind)):
                    return
        finally:
            if pairs is not None:
                pairs.close()
            if renderer is not None:
                stages.draw, stages.read_back = renderer.timings.draw_s, renderer.timings.read_s
                renderer.release()
            ctx.release()

    return run_ahead(produce, depth=QUEUE_PAIRS, name="render")


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    try:
        with path.open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
    except OSError as exc:
        raise RenderError(f"reading '{path}' for its hash: {exc.strerror or exc}") from exc
    return digest.hexdigest()


def provenance(job: RenderJob, start: int, stop: int, renderer: str) -> dict[str, ProvenanceValue]:
    """The stimulus' provenance: inputs by content hash, cameras, models, renderer, variant."""
    scene = job.scene
    values: dict[str, ProvenanceValue] = {
        "tool": "mirrorstim.authoring.render",
        "scene": scene.path.name,
        "scene_sha256": file_sha256(scene.path),
        "frames_rendered": f"{start}:{stop}",
        "renderer": renderer,
        "msaa": scene.output.msaa,
        "cameras": "display geometry" if scene.display is not None else "calibrated (CAMERA.json)",
        "models": ", ".join(f"{actor.spec.name}={actor.model.name}" for actor in job.actors),
    }
    for role, path in job.inputs:
        values[f"input.{role}"] = path.name
        if path.is_file():
            values[f"input.{role}.sha256"] = file_sha256(path)
    if scene.output.background_stimulus is not None:
        values["background"] = scene.output.background_stimulus
    for eye, camera in zip(("left", "right"), job.eyes, strict=True):
        values[f"camera.{eye}"] = (
            f"fx={camera.fx:.4f} fy={camera.fy:.4f} cx={camera.cx:.4f} cy={camera.cy:.4f} "
            f"distortion={[round(c, 9) for c in camera.distortion]} position={[round(p, 6) for p in camera.camera.position]}"
        )
    for key, value in scene.variant.items():
        values[f"variant.{key}"] = value
    return values


def _check_target(catalog: Path, stimulus_id: str, overwrite: bool) -> None:
    """Refuse, before drawing anything, an id the catalog lists already (without --overwrite)."""
    if overwrite or not catalog_path(catalog).exists():
        return
    try:
        ids = read_catalog(catalog, check_files=False).ids
    except StimulusFormatError as exc:
        raise RenderError(f"--catalog '{catalog}': {exc}") from exc
    if stimulus_id in ids:
        raise RenderError(f"catalog '{catalog}' lists {stimulus_id!r} already: pass --overwrite to replace it")


def render_stimulus(
    job: RenderJob,
    *,
    catalog: Path,
    stimulus_id: str,
    frames: tuple[int, int] | None = None,
    overwrite: bool = False,
    progress: Progress | None = None,
    register: bool = True,
    extra_provenance: Mapping[str, ProvenanceValue] | None = None,
    before_commit: Callable[[], None] | None = None,
    should_stop: ShouldStop | None = None,
) -> RenderResult:
    """Render frames A .. B - 1 (default all) of `job` into stimulus `stimulus_id` of `catalog`.

    `register=False` writes the stimulus into the catalog folder without adding it to `catalog.toml`
    (a batch's workers leave that to the one process that owns the catalog); `extra_provenance` is
    added to the manifest's provenance; `before_commit` may refuse, by raising, to put the finished
    stimulus in place (`write_stimulus`). `should_stop` is asked before each pair and before the
    stimulus is put in place: True raises `RenderStopped`, and the catalog is as it was.
    """
    start, stop = frames or (0, job.frame_count)
    _check_target(catalog, stimulus_id, overwrite)
    background = open_background(job, catalog)
    stages = StageSeconds()
    renderer: list[str] = []
    started = time.perf_counter()
    pairs = render_frames(
        job, start, stop, background=background, stages=stages, renderer_name=renderer, should_stop=should_stop
    )
    encoding = 0.0
    encoded_at = started

    def counted() -> Iterator[tuple[Frame, Frame]]:
        nonlocal encoding, encoded_at
        for done, pair in enumerate(pairs, start=1):
            handed = time.perf_counter()
            yield pair
            encoding += time.perf_counter() - handed  # the writer's work on this pair, until it asks for the next
            if progress is not None:
                progress(done, stop - start)
        encoded_at = time.perf_counter()  # what the writer does from here on is the checksum pass

    def commit() -> None:  # the last moment a stop leaves nothing behind
        if should_stop is not None and should_stop():
            raise RenderStopped("stopped after all its pairs", drawn=stop - start, total=stop - start)
        if before_commit is not None:
            before_commit()

    lefts, rights = itertools.tee(counted())  # the writer takes the eyes in lockstep: tee holds one pair
    try:
        written = write_stimulus(
            catalog, stimulus_id, (pair[0] for pair in lefts), (pair[1] for pair in rights),
            fps=job.fps, encoding=Encoding(codec=job.scene.output.codec), display_aspect=job.display_aspect,
            provenance=lambda: provenance(job, start, stop, renderer[0] if renderer else "unknown") | dict(extra_provenance or {}),
            overwrite=overwrite, catalog=catalog if register else None, before_commit=commit,
        )  # fmt: skip
    except RenderStopped as exc:
        raise RenderStopped(
            f"render of {stimulus_id!r} {exc}: nothing written to catalog '{catalog}'", drawn=exc.drawn, total=exc.total
        ) from None
    finally:
        pairs.close()
    finished = time.perf_counter()
    seconds = finished - started
    stages.encode = encoding
    stages.checksums = finished - encoded_at
    size = sum(path.stat().st_size for path in written.media.values() if path.is_file())
    return RenderResult(
        stimulus_id=stimulus_id, frames=stop - start, eye_size=job.eye_size, fps=job.fps, seconds=seconds,
        bytes=size, written=written, stages=stages,
    )  # fmt: skip
