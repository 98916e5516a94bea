"""GPU residency: per-eye texture arrays for whole stimuli, chunked past the driver's layer limit.

A stimulus becomes GPU resources in steps so that upload can be sliced between refreshes:

    pending = residency.allocate(description)   # budget check; the bytes are reserved
    pending.write(eye_frame)                      # any number of times, any eye order, any slice
    stimulus = residency.commit(pending)          # every layer written: now drawable by id
    # or residency.discard(pending) on a refusal: nothing resident changes

Each eye of a stimulus is a list of chunks, texture arrays of `array_layers(...)` layers: never more
than GL_MAX_ARRAY_TEXTURE_LAYERS (2048 on llvmpipe) or a smaller injected limit, and about CHUNK_BYTES
per array. An array is allocated with its first frame, so allocation (which llvmpipe pays by clearing
fresh memory) is spread over the upload in slices as small as the upload's. Frame k lives in chunk
k // layers, layer k % layers. RGB frames are one RGB8 array per chunk, which drivers store as 4 bytes
a texel; YUV frames are three R8 arrays (Y, U, V) converted in the fragment shader. Byte accounting
uses what the driver stores, and a load past the budget is refused with the figures. On llvmpipe a
chunk's memory is mapped in one call before its arrays take it (`presenter.gpu.host_memory`): a page
fault per page cost more than decoding the frames.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import moderngl

from presenter.errors import StimulusError
from presenter.gpu.host_memory import Prefault
from presenter.media.frames import EYES, Eye, EyeFrame, PlaneFormat, StimulusDescription
from presenter.media.stages import StageClock

__all__ = [
    "CHUNK_BYTES",
    "EyeTextures",
    "PendingStimulus",
    "Residency",
    "ResidentStimulus",
    "array_layers",
    "eye_gpu_bytes",
    "format_bytes",
    "layers_per_chunk",
    "stimulus_gpu_bytes",
]

log = logging.getLogger(__name__)

# About this many bytes per texture array (within the driver's layer limit): small arrays spread the
# allocation over the upload, a slice at a time.
CHUNK_BYTES = 8_000_000

# Bytes a texel of an N-component 8-bit texture takes in the driver: RGB8 is padded to RGBA8.
_TEXEL_BYTES = {1: 1, 2: 2, 3: 4, 4: 4}


def _plane_components(pixels: PlaneFormat) -> tuple[int, ...]:
    return (3,) if pixels.kind == "rgb" else (1, 1, 1)


def _plane_sizes(pixels: PlaneFormat) -> tuple[tuple[int, int], ...]:
    if pixels.kind == "rgb":
        return ((pixels.width, pixels.height),)
    chroma = (pixels.chroma_width, pixels.chroma_height)
    return ((pixels.width, pixels.height), chroma, chroma)


def eye_gpu_bytes(pixels: PlaneFormat, frame_count: int) -> int:
    """Bytes one eye of `frame_count` frames takes on the GPU (as the driver stores it)."""
    per_layer = sum(
        width * height * _TEXEL_BYTES[components] * pixels.sample_bytes
        for (width, height), components in zip(_plane_sizes(pixels), _plane_components(pixels), strict=True)
    )
    return per_layer * frame_count


def array_layers(pixels: PlaneFormat, max_layers: int, chunk_bytes: int = CHUNK_BYTES) -> int:
    """Layers per texture array of one eye: about `chunk_bytes` of them, from 1 to `max_layers`."""
    return max(1, min(max_layers, chunk_bytes // eye_gpu_bytes(pixels, 1)))


def stimulus_gpu_bytes(description: StimulusDescription) -> int:
    """Bytes a whole stimulus (both eyes) takes on the GPU."""
    return 2 * eye_gpu_bytes(description.pixels, description.frame_count)


def format_bytes(count: int) -> str:
    """'443.0 MB' style (10^6 bytes), for messages and tables."""
    return f"{count / 1e6:.1f} MB"


@dataclass(slots=True, kw_only=True, eq=False)
class EyeTextures:
    """The texture arrays of one eye: `chunks[c]` holds the plane arrays (RGB, or Y, U, V) of chunk c.

    A chunk is allocated when its first frame is written (`writable`), so allocating a long stimulus
    is spread over its upload instead of stalling the decoders before the first frame.
    """

    ctx: Any
    pixels: PlaneFormat
    frame_count: int
    max_layers: int
    prefault: Prefault | None = None  # llvmpipe: map a new chunk's memory in one call (`host_memory`)
    chunks: list[tuple[Any, ...] | None] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.chunks = [None] * len(layers_per_chunk(self.frame_count, self.max_layers))

    def _check(self, frame: int) -> None:
        if not 0 <= frame < self.frame_count:
            raise StimulusError(f"frame {frame}: expected 0 <= frame < {self.frame_count}")

    def locate(self, frame: int) -> tuple[tuple[Any, ...], int]:
        """(plane texture arrays, layer) holding frame `frame`."""
        self._check(frame)
        chunk = self.chunks[frame // self.max_layers]
        if chunk is None:
            raise StimulusError(f"frame {frame}: its texture array was never written")
        return chunk, frame % self.max_layers

    def writable(self, frame: int) -> tuple[tuple[Any, ...], int, int]:
        """Like `locate`, allocating the frame's chunk first if needed (moderngl.Error if that fails);
        the third value is the bytes allocated now (0 if the chunk existed)."""
        self._check(frame)
        index = frame // self.max_layers
        allocated_bytes = 0
        if self.chunks[index] is None:
            layers = min(self.max_layers, self.frame_count - index * self.max_layers)
            if self.prefault is not None:
                self.prefault.before_allocating(eye_gpu_bytes(self.pixels, layers))
            planes = zip(_plane_sizes(self.pixels), _plane_components(self.pixels), strict=True)
            allocated: list[Any] = []
            try:
                for (width, height), components in planes:
                    # 10-, 12- and 16-bit samples stay 16-bit (normalised) textures; the compositor rescales
                    # the deep YUV codes (16-bit RGB samples as code / 65535, as they are)
                    dtype = "f1" if self.pixels.bits == 8 else "nu2"
                    allocated.append(self.ctx.texture_array((width, height, layers), components, dtype=dtype))
            except moderngl.Error:
                for texture in allocated:
                    texture.release()
                raise
            self.chunks[index] = tuple(allocated)
            allocated_bytes = eye_gpu_bytes(self.pixels, layers)
        return (*self.locate(frame), allocated_bytes)

    def release(self) -> None:
        for chunk in self.chunks:
            for texture in chunk or ():
                texture.release()
        self.chunks = [None] * len(self.chunks)


@dataclass(slots=True, kw_only=True, eq=False)
class ResidentStimulus:
    """A stimulus whose every eye frame is on the GPU."""

    description: StimulusDescription
    eyes: dict[Eye, EyeTextures]
    gpu_bytes: int

    @property
    def stimulus_id(self) -> str:
        return self.description.stimulus_id

    def locate(self, eye: Eye, frame: int) -> tuple[tuple[Any, ...], int]:
        """(plane texture arrays, layer) of `eye`'s frame `frame`."""
        return self.eyes[eye].locate(frame)

    def release(self) -> None:
        for textures in self.eyes.values():
            textures.release()


@dataclass(slots=True, kw_only=True, eq=False)
class PendingStimulus:
    """A stimulus being uploaded: allocated and counted against the budget, not drawable yet."""

    description: StimulusDescription
    eyes: dict[Eye, EyeTextures]
    gpu_bytes: int
    written: dict[Eye, set[int]] = field(default_factory=lambda: {"left": set(), "right": set()})
    bytes_written: int = 0
    released: bool = False

    @property
    def frames_written(self) -> int:
        return sum(len(indices) for indices in self.written.values())

    @property
    def complete(self) -> bool:
        return all(len(self.written[eye]) == self.description.frame_count for eye in EYES)

    def write(self, frame: EyeFrame, clock: StageClock | None = None) -> int:
        """Upload one eye frame into its layer; returns the bytes uploaded plus any allocated for it.

        `clock` (when profiling) gets an `allocate` lap (the frame's texture array, if new) and an
        `upload` lap."""
        if self.released:
            raise StimulusError(f"stimulus {self.description.stimulus_id!r}: upload after it was discarded")
        shapes = self.description.pixels.plane_shapes
        got = tuple(plane.shape for plane in frame.planes)
        if got != shapes:
            raise StimulusError(
                f"stimulus {self.description.stimulus_id!r}: {frame.eye} frame {frame.index}: "
                f"planes {got}, expected {shapes}"
            )
        try:
            textures, layer, allocated = self.eyes[frame.eye].writable(frame.index)
        except moderngl.Error as exc:
            raise StimulusError(
                f"stimulus {self.description.stimulus_id!r} ({_source_name(self.description)}): GPU allocation "
                f"failed at {frame.eye} frame {frame.index}: {exc}"
            ) from exc
        if clock is not None:
            clock.lap("allocate")
        for texture, plane in zip(textures, frame.planes, strict=True):
            width, height = texture.width, texture.height
            texture.write(plane if plane.flags.c_contiguous else plane.copy(), viewport=(0, 0, layer, width, height, 1))
        self.written[frame.eye].add(frame.index)
        self.bytes_written += frame.nbytes
        if clock is not None:
            clock.lap("upload")
        return frame.nbytes + allocated

    def _release(self) -> None:
        if not self.released:
            for textures in self.eyes.values():
                textures.release()
            self.released = True


class Residency:
    """Every stimulus resident on one GL context, with byte accounting and an optional budget.

    `max_layers` caps the layers of one texture array below the driver's limit (tests inject a small
    value to cross chunk boundaries with few frames); each array holds about `chunk_bytes`.
    `budget_bytes=None` means no budget.
    """

    def __init__(
        self,
        ctx: moderngl.Context,
        *,
        budget_bytes: int | None = None,
        max_layers: int | None = None,
        chunk_bytes: int = CHUNK_BYTES,
    ):
        driver_layers = int(ctx.info["GL_MAX_ARRAY_TEXTURE_LAYERS"])
        if max_layers is not None and max_layers < 1:
            raise StimulusError(f"max_layers {max_layers}: expected >= 1")
        if budget_bytes is not None and budget_bytes < 0:
            raise StimulusError(f"GPU memory budget {budget_bytes} bytes: expected >= 0")
        self.ctx = ctx
        self.driver_max_layers = driver_layers
        self.max_layers = min(driver_layers, max_layers) if max_layers else driver_layers
        self.chunk_bytes = chunk_bytes
        self.budget_bytes = budget_bytes
        self.prefault = Prefault.for_context(ctx)
        self._resident: dict[str, ResidentStimulus] = {}
        self._pending: list[PendingStimulus] = []

    def __contains__(self, stimulus_id: object) -> bool:
        return stimulus_id in self._resident

    def __iter__(self) -> Iterator[ResidentStimulus]:
        return iter(list(self._resident.values()))

    @property
    def resident_bytes(self) -> int:
        """Bytes of committed stimuli plus those being uploaded (both occupy GPU memory)."""
        return sum(s.gpu_bytes for s in self._resident.values()) + sum(p.gpu_bytes for p in self._pending)

    def get(self, stimulus_id: str) -> ResidentStimulus:
        if stimulus_id not in self._resident:
            loaded = ", ".join(sorted(self._resident)) or "none"
            raise StimulusError(f"stimulus {stimulus_id!r} is not resident on the GPU (resident: {loaded})")
        return self._resident[stimulus_id]

    def check_budget(self, description: StimulusDescription) -> int:
        """The bytes `description` needs; raises StimulusError with the figures when over budget."""
        needed = stimulus_gpu_bytes(description)
        resident = self.resident_bytes
        if self.budget_bytes is not None and needed + resident > self.budget_bytes:
            raise StimulusError(
                f"stimulus {description.stimulus_id!r} ({_source_name(description)}): over the GPU memory "
                f"budget: needs {format_bytes(needed)} ({needed} bytes), {format_bytes(resident)} resident "
                f"({resident} bytes), budget {format_bytes(self.budget_bytes)} ({self.budget_bytes} bytes); "
                f"unload a stimulus or raise the rig's GPU memory budget"
            )
        return needed

    def allocate(self, description: StimulusDescription) -> PendingStimulus:
        """Reserve and allocate GPU memory for `description` (refused over budget)."""
        needed = self.check_budget(description)
        eyes = {
            eye: EyeTextures(
                ctx=self.ctx,
                pixels=description.pixels,
                frame_count=description.frame_count,
                max_layers=array_layers(description.pixels, self.max_layers, self.chunk_bytes),
                prefault=self.prefault,
            )
            for eye in EYES
        }
        pending = PendingStimulus(description=description, eyes=eyes, gpu_bytes=needed)
        self._pending.append(pending)
        chunks = len(eyes["left"].chunks)
        log.debug("reserved %r: %s in %d array(s) per eye", description.stimulus_id, format_bytes(needed), chunks)
        return pending

    def commit(self, pending: PendingStimulus) -> ResidentStimulus:
        """Make a fully written upload drawable; replaces a resident stimulus of the same id."""
        if pending not in self._pending:
            raise StimulusError(f"stimulus {pending.description.stimulus_id!r}: commit of an unknown upload")
        if not pending.complete:
            description = pending.description
            counts = ", ".join(f"{eye} {len(pending.written[eye])}" for eye in EYES)
            raise StimulusError(
                f"stimulus {description.stimulus_id!r} ({_source_name(description)}): frame count mismatch: "
                f"uploaded {counts} of {description.frame_count} frames per eye"
            )
        self._pending.remove(pending)
        stimulus = ResidentStimulus(description=pending.description, eyes=pending.eyes, gpu_bytes=pending.gpu_bytes)
        previous = self._resident.pop(stimulus.stimulus_id, None)
        if previous is not None:
            previous.release()
        self._resident[stimulus.stimulus_id] = stimulus
        return stimulus

    def discard(self, pending: PendingStimulus) -> None:
        """Free an upload that will not be committed (refused or cancelled); idempotent."""
        if pending in self._pending:
            self._pending.remove(pending)
        pending._release()

    def unload(self, stimulus_id: str) -> int:
        """Free a resident stimulus; returns the bytes freed."""
        stimulus = self.get(stimulus_id)
        del self._resident[stimulus_id]
        stimulus.release()
        return stimulus.gpu_bytes

    def release(self) -> None:
        """Free everything (resident and pending)."""
        for pending in list(self._pending):
            self.discard(pending)
        for stimulus_id in list(self._resident):
            self.unload(stimulus_id)


def _source_name(description: StimulusDescription) -> str:
    return ", ".join(str(path) for path in description.sources) or "in memory"


def layers_per_chunk(frame_count: int, max_layers: int) -> list[int]:
    """How many layers each chunk of an eye holds (for inspect and tests)."""
    return [min(max_layers, frame_count - first) for first in range(0, frame_count, max_layers)]
