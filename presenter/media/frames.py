"""CPU-side descriptions of a stereo stimulus: its per-eye pixel format and its decoded eye frames.

A `StimulusDescription` says everything the GPU needs to allocate a stimulus before any pixel is
decoded: frame count, per-eye size, plane layout (RGB, or Y/U/V planes with their subsampling),
colour matrix and range, display aspect. An `EyeFrame` is one decoded eye image as numpy planes:

    kind "rgb": planes = (rgb,)          rgb (H, W, 3) uint8, row 0 at the top
    kind "yuv": planes = (y, u, v)       y (H, W) uint8, u and v (CH, CW) uint8

A `EyeFrameSource` delivers the eye frames of one stimulus (from a decoder running in threads, or from
arrays in memory: `ArraySource`) and does the end-of-stream checks; `presenter.gpu` consumes it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Protocol

import numpy as np

from presenter.errors import StimulusError

__all__ = [
    "EYES",
    "ArraySource",
    "ColorMatrix",
    "ColorRange",
    "Eye",
    "EyeFrame",
    "EyeFrameSource",
    "PixelKind",
    "PlaneFormat",
    "StimulusDescription",
]

Eye = Literal["left", "right"]
EYES: tuple[Eye, Eye] = ("left", "right")
PixelKind = Literal["rgb", "yuv"]
ColorMatrix = Literal["bt601", "bt709"]
ColorRange = Literal["full", "limited"]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlaneFormat:
    """The pixel format of one eye's frames as the GPU stores them."""

    kind: PixelKind
    width: int
    height: int
    chroma_width: int = 0
    chroma_height: int = 0
    matrix: ColorMatrix = "bt601"
    range: ColorRange = "full"
    bits: int = 8  # bits per sample: 8 (uint8 planes), or 10 / 12 (YUV), 16 (RGB) held in uint16 planes

    def __post_init__(self) -> None:
        if self.bits not in ((8, 10, 12) if self.kind == "yuv" else (8, 16)):
            raise StimulusError(f"{self.kind} planes of {self.bits} bits: expected 8, or 10 or 12 for YUV, 16 for RGB")
        if self.width <= 0 or self.height <= 0:
            raise StimulusError(f"eye frame size {self.width}x{self.height}: expected positive width and height")
        if self.kind == "yuv" and (self.chroma_width <= 0 or self.chroma_height <= 0):
            raise StimulusError(
                f"yuv chroma size {self.chroma_width}x{self.chroma_height}: expected positive width and height"
            )

    @property
    def plane_shapes(self) -> tuple[tuple[int, ...], ...]:
        """numpy shapes of the planes of one eye frame."""
        if self.kind == "rgb":
            return ((self.height, self.width, 3),)
        chroma = (self.chroma_height, self.chroma_width)
        return ((self.height, self.width), chroma, chroma)

    @property
    def sample_bytes(self) -> int:
        return 1 if self.bits == 8 else 2

    @property
    def frame_bytes(self) -> int:
        """Bytes of one eye frame in CPU memory (the decoded planes)."""
        return sum(math.prod(shape) for shape in self.plane_shapes) * self.sample_bytes

    @property
    def subsampling(self) -> str:
        """'4:2:0', '4:2:2', '4:4:4', ... for YUV; 'rgb' for RGB."""
        if self.kind == "rgb":
            return "rgb"
        h_factor = self.width / self.chroma_width
        v_factor = self.height / self.chroma_height
        names = {(1, 1): "4:4:4", (2, 1): "4:2:2", (2, 2): "4:2:0", (1, 2): "4:4:0", (4, 1): "4:1:1"}
        return names.get((round(h_factor), round(v_factor)), f"1/{h_factor:g}x1/{v_factor:g}")


@dataclass(frozen=True, slots=True, kw_only=True)
class StimulusDescription:
    """What a stimulus is, before it is decoded: enough to allocate it on the GPU and to inspect it.

    `display_aspect` is the width/height the eye image is shown at (768x288 PAL fields: 4/3), which may
    differ from the pixel aspect of `pixels`. `sources` are the media files (or folders) read.
    """

    stimulus_id: str
    sources: tuple[Path, ...]
    layout: str
    frame_count: int
    fps: float
    pixels: PlaneFormat
    display_aspect: float
    codec: str = ""
    pixel_format: str = ""
    swap_eyes: bool = False
    checksums: bool = False

    def __post_init__(self) -> None:
        if self.frame_count <= 0:
            raise StimulusError(f"stimulus {self.stimulus_id!r}: frame count {self.frame_count}: expected >= 1")
        if not (self.fps > 0 and math.isfinite(self.fps)):
            raise StimulusError(f"stimulus {self.stimulus_id!r}: fps {self.fps}: expected a positive number")
        if not (self.display_aspect > 0 and math.isfinite(self.display_aspect)):
            raise StimulusError(
                f"stimulus {self.stimulus_id!r}: display aspect {self.display_aspect}: expected a positive number"
            )

    @property
    def duration_s(self) -> float:
        return self.frame_count / self.fps


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class EyeFrame:
    """One decoded eye image: `planes` as described in the module docstring."""

    eye: Eye
    index: int
    planes: tuple[np.ndarray, ...]

    @property
    def nbytes(self) -> int:
        return sum(int(plane.nbytes) for plane in self.planes)


class EyeFrameSource(Protocol):
    """The eye frames of one stimulus, in any order between eyes, each eye in frame order.

    `take(block=False)` returns the next decoded frame, or None when none is ready yet (or, with
    `block=True`, only once the source is finished). It raises `StimulusError` for a refusal found
    while decoding (count, checksum, truncation); `finished` is True once every frame was taken and the
    end-of-stream checks passed. `close()` stops any worker and may be called at any time, repeatedly.
    """

    @property
    def description(self) -> StimulusDescription: ...

    @property
    def finished(self) -> bool: ...

    def take(self, *, block: bool) -> EyeFrame | None: ...

    def close(self) -> None: ...


@dataclass(slots=True, kw_only=True, eq=False)
class ArraySource:
    """A `EyeFrameSource` over frames already in memory (tests, generated stimuli, benchmarks).

    `left` and `right` are sequences of per-frame plane tuples in the format of `description.pixels`.
    """

    description: StimulusDescription
    left: Sequence[tuple[np.ndarray, ...]]
    right: Sequence[tuple[np.ndarray, ...]]
    _pending: Iterator[EyeFrame] | None = field(default=None, init=False)
    _finished: bool = field(default=False, init=False)
    _closed: bool = field(default=False, init=False)

    def __post_init__(self) -> None:
        counts = {"left": len(self.left), "right": len(self.right)}
        if counts["left"] != counts["right"] or counts["left"] != self.description.frame_count:
            raise StimulusError(
                f"stimulus {self.description.stimulus_id!r}: frame count mismatch: left {counts['left']}, "
                f"right {counts['right']}, description {self.description.frame_count}"
            )
        shapes = self.description.pixels.plane_shapes
        dtype = np.uint8 if self.description.pixels.bits == 8 else np.uint16  # 10 and 12 bits: in uint16
        for eye, frames in (("left", self.left), ("right", self.right)):
            for index, planes in enumerate(frames):
                got = tuple(plane.shape for plane in planes)
                if got != shapes or any(plane.dtype != dtype for plane in planes):
                    raise StimulusError(
                        f"stimulus {self.description.stimulus_id!r}: {eye} frame {index}: planes {got}: "
                        f"expected {np.dtype(dtype).name} planes of shapes {shapes}"
                    )

    @classmethod
    def from_rgb(
        cls,
        left: np.ndarray,
        right: np.ndarray,
        *,
        stimulus_id: str = "arrays",
        fps: float = 50.0,
        display_aspect: float | None = None,
    ) -> ArraySource:
        """A source over two (N, H, W, 3) uint8 arrays; the display aspect defaults to W/H."""
        if left.ndim != 4 or left.shape != right.shape or left.shape[-1] != 3:
            raise StimulusError(f"arrays {left.shape} and {right.shape}: expected two equal (N, H, W, 3) arrays")
        count, height, width, _ = left.shape
        pixels = PlaneFormat(kind="rgb", width=width, height=height)
        description = StimulusDescription(
            stimulus_id=stimulus_id,
            sources=(),
            layout="separate",
            frame_count=count,
            fps=fps,
            pixels=pixels,
            display_aspect=display_aspect or width / height,
            codec="rawvideo",
            pixel_format="rgb24",
        )
        return cls(
            description=description,
            left=[(np.ascontiguousarray(frame),) for frame in left],
            right=[(np.ascontiguousarray(frame),) for frame in right],
        )

    @property
    def finished(self) -> bool:
        return self._finished

    def take(self, *, block: bool) -> EyeFrame | None:
        if self._closed:
            return None
        if self._pending is None:
            self._pending = self._frames()
        frame = next(self._pending, None)
        if frame is None:
            self._finished = True
        return frame

    def close(self) -> None:
        self._closed = True

    def _frames(self) -> Iterator[EyeFrame]:
        for index, (left, right) in enumerate(zip(self.left, self.right, strict=True)):
            yield EyeFrame(eye="left", index=index, planes=left)
            yield EyeFrame(eye="right", index=index, planes=right)
