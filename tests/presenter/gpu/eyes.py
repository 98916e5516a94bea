"""Test helpers: cut each displayed eye out of read-back buffers, and make tagged stimuli in memory."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from presenter.gpu.settings import CompositorSettings
from presenter.media.frames import ArraySource, ColorMatrix, ColorRange, PlaneFormat, StimulusDescription
from protocol.testpattern import Tag, decode_tag, make_stereo_frames

OTHER = {"left": "right", "right": "left"}
# anaglyph glasses -> (a colour channel the left filter passes, one the right filter passes)
ANAGLYPH_CHANNELS = {"dubois": (0, 1), "red-cyan": (0, 1), "green-magenta": (1, 0), "amber-blue": (0, 2)}


def eye_images(settings: CompositorSettings, images: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Display eye -> what that eye receives, cut out of the buffers the way the mode multiplexes it."""
    mode = settings.mode
    if set(images) == {"left", "right"}:
        return dict(images)
    screen = images["screen"]
    height, width = screen.shape[:2]
    if mode in ("side-by-side", "dual-projector"):
        return {"left": screen[:, : width // 2], "right": screen[:, width // 2 :]}
    if mode == "top-bottom":
        return {"left": screen[: height // 2], "right": screen[height // 2 :]}
    if mode == "row-interleaved":
        parity = 0 if settings.left_row_parity == "even" else 1
        return {"left": screen[parity::2], "right": screen[1 - parity :: 2]}
    if mode == "column-interleaved":
        parity = 0 if settings.left_column_parity == "even" else 1
        return {"left": screen[:, parity::2], "right": screen[:, 1 - parity :: 2]}
    if mode == "checkerboard":
        parity = 0 if settings.left_cell_parity == "even" else 1
        rows = range(height)
        left = np.stack([screen[r, (parity + r) % 2 :: 2][: width // 2] for r in rows])
        right = np.stack([screen[r, (1 - parity + r) % 2 :: 2][: width // 2] for r in rows])
        return {"left": left, "right": right}
    if mode == "anaglyph":
        # black-and-white tag cells: each eye's filter passes one channel of its own (Dubois or plain)
        left_channel, right_channel = ANAGLYPH_CHANNELS[settings.anaglyph.replace("-dubois", "")]
        return {"left": screen[..., left_channel], "right": screen[..., right_channel]}
    return {"left" if mode == "mono-left" else "right": screen}


def decoded_tags(settings: CompositorSettings, images: dict[str, np.ndarray]) -> dict[str, Tag]:
    return {eye: decode_tag(np.ascontiguousarray(image)) for eye, image in eye_images(settings, images).items()}


def expected_tags(settings: CompositorSettings, frame: int) -> dict[str, Tag]:
    """What each displayed eye must show for stimulus frame `frame`."""
    shown = {"mono-left": ("left",), "mono-right": ("right",)}.get(settings.mode, ("left", "right"))
    tags = {}
    for eye in shown:
        transform = settings.transform(eye)
        stimulus_eye = OTHER[eye] if settings.swap_eyes else eye
        tags[eye] = Tag(eye=stimulus_eye, index=frame, mirrored_h=transform.mirror_h, mirrored_v=transform.mirror_v)
    return tags


def rgb_to_yuv420(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BT.601 limited-range 4:2:0 planes of an (H, W, 3) uint8 image (chroma: 2x2 means)."""
    value = rgb.astype(np.float64) / 255.0
    r, g, b = value[..., 0], value[..., 1], value[..., 2]
    y = 0.299 * r + 0.587 * g + 0.114 * b
    cb = (b - y) / 1.772
    cr = (r - y) / 1.402
    height, width = y.shape

    def sub(plane: np.ndarray) -> np.ndarray:
        return plane.reshape(height // 2, 2, width // 2, 2).mean(axis=(1, 3))

    y8 = np.clip(np.round(16 + 219 * y), 0, 255).astype(np.uint8)
    u8 = np.clip(np.round(128 + 224 * sub(cb)), 0, 255).astype(np.uint8)
    v8 = np.clip(np.round(128 + 224 * sub(cr)), 0, 255).astype(np.uint8)
    return y8, u8, v8


def tagged_source(
    frames: int, *, width: int = 160, height: int = 120, kind: str = "rgb", stimulus_id: str = "tagged"
) -> ArraySource:
    """A test-pattern stimulus in memory, as RGB frames or BT.601 limited YUV 4:2:0 planes."""
    left, right = make_stereo_frames(frames, width, height)
    if kind == "rgb":
        return ArraySource.from_rgb(left, right, stimulus_id=stimulus_id)
    return yuv_source(
        [rgb_to_yuv420(frame) for frame in left],
        [rgb_to_yuv420(frame) for frame in right],
        stimulus_id=stimulus_id,
        matrix="bt601",
        color_range="limited",
    )


def yuv_source(
    left: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    right: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    stimulus_id: str = "arrays",
    fps: float = 50.0,
    matrix: ColorMatrix = "bt601",
    color_range: ColorRange = "limited",
) -> ArraySource:
    """A source over per-frame (Y, U, V) plane tuples, as a decoder of a 4:2:0 movie hands them on."""
    y, u, _ = left[0]
    pixels = PlaneFormat(kind="yuv", width=y.shape[1], height=y.shape[0], chroma_width=u.shape[1],
                         chroma_height=u.shape[0], matrix=matrix, range=color_range)  # fmt: skip
    description = StimulusDescription(
        stimulus_id=stimulus_id, sources=(), layout="separate", frame_count=len(left), fps=fps, pixels=pixels,
        display_aspect=y.shape[1] / y.shape[0], codec="rawvideo",
        pixel_format=f"yuv{pixels.subsampling.replace(':', '')}p",
    )  # fmt: skip
    return ArraySource(description=description, left=list(left), right=list(right))
