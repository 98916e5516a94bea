"""The test-pattern stimulus: eye-frames that say which eye and which frame they are, and their decoder.

Every eye-frame carries a machine-readable tag (eye, frame index, check value) twice, and a
human-readable "L"/"R" and five-digit frame number on a background tinted per eye (left pink-red,
right light blue), so a test reading back any output can prove the eye and the frame, and a person
checking a rig by eye sees which eye is which. Pure numpy.

Frame layout, in fractions of the frame's width W and height H (so it scales with any frame size)::

    +--------------------------------------------------+
    |          [ tag block, top copy ]                 |   x 0.15..0.85 W, y 0.04..0.27 H
    |  L                  (centre)        00042        |   y 0.33..0.67 H: "L"/"R" x 0.04..0.44,
    |          [ tag block, bottom copy ]              |   number x 0.56..0.96; y 0.73..0.96 H
    +--------------------------------------------------+

The centre (a fixation spot, radius ~3 % of H) and the corners (a photodiode patch, ~8 % of H) are
left to the background; a corner patch can only ever reach one copy, and either copy decodes alone.

Tag block: 6 rows x 24 columns of equal cells (``#`` dark = black, ``.`` light = white, ``d`` data)::

    ........................    row 0  quiet ring (light)
    .######################.    row 1  solid bar (the finder)
    .#dddddddddddddddddddd..    row 2  data bits 39..20, left to right
    .#dddddddddddddddddddd#.    row 3  data bits 19..0
    .#.#.#.#.#.#.#.#.#.#.#..    row 4  clock track
    ........................    row 5  quiet ring

The dark ring (rows 1-4, columns 1-22) has a solid top row and a solid left column; its bottom row
and right column alternate dark/light, starting dark at the solid corners. A mirrored image shows the
solid column on the right (mirrored left-right, `mirrored_h`) and/or the solid row at the bottom
(mirrored top-bottom, `mirrored_v`): the ring alone says which, whatever the data.

Code word (40 bits, a data cell is dark for a 1)::

    payload = MAGIC (7 bits, 0b1011001) << 17 | eye (1 bit: 0 left, 1 right) << 16 | index (16 bits)
    word    = (payload << 16 | CRC16(payload as 3 bytes, big-endian)) XOR 0x5DA31EC974

CRC16 is CRC-16/CCITT-FALSE (polynomial 0x1021, initial 0xFFFF, no reflection, no final XOR; its check
value over b"123456789" is 0x29B1). The XOR mask whitens the word so that no index draws long dark runs
in the data rows. A reading is accepted only if the quiet ring, the solid sides and both clock tracks
are all right, every cell is clearly dark or light, the magic matches and the CRC-16 checks out: a
misread raises `TagError` instead of returning a wrong tag. How blocks are found is described in
`protocol.testpattern.tag_decode`.

Tested to decode after M-JPEG and x264 at PyAV's default quality, scaling by 0.5x and 2x in each axis
independently, mirroring, embedding in a larger uniform background, YUV 4:2:0 limited-range round trips
and fixation-spot and photodiode overlays, for eye images of about 160 x 120 pixels and larger.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from protocol.errors import TagError
from protocol.testpattern.tag_code import EYES, GRID_COLS, GRID_ROWS, INDEX_MAX, Eye, tag_grid
from protocol.testpattern.tag_decode import BlockReading, find_blocks
from protocol.testpattern.tag_font import draw_text

__all__ = [
    "COPY_BOXES",
    "EYE_TINTS",
    "MAX_SIZE_PX",
    "MIN_HEIGHT_PX",
    "MIN_WIDTH_PX",
    "Tag",
    "decode_tag",
    "find_tags",
    "iter_stereo_frames",
    "make_frame",
    "make_stereo_frames",
]

MIN_WIDTH_PX: Final = 64
MIN_HEIGHT_PX: Final = 48
MAX_SIZE_PX: Final = 16384
EYE_TINTS: Final[dict[Eye, tuple[int, int, int]]] = {"left": (240, 150, 150), "right": (150, 180, 240)}
COPY_BOXES: Final = ((0.15, 0.04, 0.85, 0.27), (0.15, 0.73, 0.85, 0.96))  # (x0, y0, x1, y1) of W, H
_LETTER_BOX: Final = (0.04, 0.33, 0.44, 0.67)
_NUMBER_BOX: Final = (0.56, 0.33, 0.96, 0.67)
_DISPLAY_ASPECT: Final = 4 / 3  # text is drawn with square font pixels on a 4:3 display
_INK: Final = (0, 0, 0)


@dataclass(frozen=True, slots=True, kw_only=True)
class Tag:
    """What an image's test-pattern tag says: the eye, the frame index and how the image is mirrored.

    `mirrored_h` is a left-right mirror (rear projection), `mirrored_v` a top-bottom one.
    """

    eye: Eye
    index: int
    mirrored_h: bool
    mirrored_v: bool


def _check_size(width: object, height: object) -> None:
    for name, value, low in (("width", width, MIN_WIDTH_PX), ("height", height, MIN_HEIGHT_PX)):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= MAX_SIZE_PX:
            raise TagError(f"test pattern: {name} = {value!r}: expected an int in {low}..{MAX_SIZE_PX} pixels")


def _check_index(index: object) -> None:
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index <= INDEX_MAX:
        raise TagError(f"test pattern: index = {index!r}: expected an int in 0..{INDEX_MAX}")


def _box_px(box: tuple[float, float, float, float], width: int, height: int) -> tuple[int, int, int, int]:
    x0, y0, x1, y1 = box
    return round(x0 * width), round(y0 * height), round(x1 * width), round(y1 * height)


def _paint_grid(frame: NDArray[np.uint8], grid: NDArray[np.uint8], box_px: tuple[int, int, int, int]) -> None:
    x0, y0, x1, y1 = box_px
    x_edges = np.round(np.linspace(x0, x1, GRID_COLS + 1)).astype(np.intp)
    y_edges = np.round(np.linspace(y0, y1, GRID_ROWS + 1)).astype(np.intp)
    cols = np.searchsorted(x_edges, np.arange(x0, x1), side="right") - 1
    rows = np.searchsorted(y_edges, np.arange(y0, y1), side="right") - 1
    strips = np.where(grid[:, cols] == 1, np.uint8(0), np.uint8(255))  # one pixel row per cell row
    frame[y0:y1, x0:x1] = strips[rows][..., None]


def make_frame(*, eye: Eye, index: int, width: int, height: int) -> NDArray[np.uint8]:
    """One test-pattern eye-frame, `height x width x 3` uint8 RGB, tagged with `eye` and `index`."""
    if eye not in EYES:
        raise TagError(f"test pattern: eye = {eye!r}: expected one of {', '.join(EYES)}")
    _check_index(index)
    _check_size(width, height)
    row = np.tile(np.array(EYE_TINTS[eye], dtype=np.uint8), (width, 1))
    frame = np.repeat(row[None], height, axis=0)
    grid = tag_grid(eye, index)
    for box in COPY_BOXES:
        _paint_grid(frame, grid, _box_px(box, width, height))
    pixel_aspect = _DISPLAY_ASPECT * height / width
    for text, box in (("L" if eye == "left" else "R", _LETTER_BOX), (f"{index:05d}", _NUMBER_BOX)):
        draw_text(frame, text, box_px=_box_px(box, width, height), pixel_aspect=pixel_aspect, colour=_INK)
    return frame


def iter_stereo_frames(
    n: int, width: int, height: int, *, start: int = 0
) -> Iterator[tuple[NDArray[np.uint8], NDArray[np.uint8]]]:
    """(left, right) eye-frames for frame indices `start` .. `start + n - 1`, one pair at a time."""
    _check_run(n, start, width, height)
    return _iter_pairs(n, width, height, start)


def _check_run(n: object, start: object, width: object, height: object) -> None:
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise TagError(f"test pattern: n = {n!r}: expected an int >= 0 frames")
    _check_index(start)
    if n and isinstance(start, int):
        _check_index(start + n - 1)
    _check_size(width, height)


def _iter_pairs(n: int, width: int, height: int, start: int) -> Iterator[tuple[NDArray[np.uint8], NDArray[np.uint8]]]:
    for index in range(start, start + n):
        yield (
            make_frame(eye="left", index=index, width=width, height=height),
            make_frame(eye="right", index=index, width=width, height=height),
        )


def make_stereo_frames(
    n: int, width: int, height: int, *, start: int = 0
) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """All `n` frames of both eyes at once: (left, right), each `n x height x width x 3` uint8 RGB."""
    _check_run(n, start, width, height)
    left = np.empty((n, height, width, 3), dtype=np.uint8)
    right = np.empty_like(left)
    for k, (frame_l, frame_r) in enumerate(_iter_pairs(n, width, height, start)):
        left[k], right[k] = frame_l, frame_r
    return left, right


def find_tags(image: NDArray[np.generic]) -> tuple[BlockReading, ...]:
    """Every valid tag block in `image` (gray HxW, RGB HxWx3 or RGBA HxWx4, uint8), with its box.

    For images that hold several eye-frames (a whole side-by-side screen, say); empty if none is found.
    """
    return tuple(find_blocks(image)[0])


def decode_tag(image: NDArray[np.generic]) -> Tag:
    """The tag of the one test-pattern eye-frame shown in `image` (gray HxW or RGB HxWx3 uint8).

    The frame may sit anywhere in the image, scaled, mirrored or compressed (see the module docstring).
    Raises `TagError` when no block passes every check, or when the blocks found disagree.
    """
    readings, reasons = find_blocks(image)
    size = f"{image.shape[1]}x{image.shape[0]}"
    if not readings:
        if not reasons:
            raise TagError(
                f"decode_tag: no test-pattern tag in a {size} image: nothing looks like a tag's finder bar "
                "(a dark run of at least 33 px between light pixels, at least 2 rows tall)"
            )
        counts = {reason: reasons.count(reason) for reason in reasons}
        why = "; ".join(f"{reason} ({count}x)" for reason, count in sorted(counts.items()))
        raise TagError(
            f"decode_tag: no valid test-pattern tag in a {size} image: {len(reasons)} candidate "
            f"block(s) rejected: {why}"
        )
    tags = {Tag(eye=r.eye, index=r.index, mirrored_h=r.mirrored_h, mirrored_v=r.mirrored_v) for r in readings}
    if len(tags) > 1:
        found = ", ".join(sorted(f"{t.eye} {t.index} (mirrored h={t.mirrored_h}, v={t.mirrored_v})" for t in tags))
        raise TagError(
            f"decode_tag: the {size} image holds disagreeing tags: {found}; expected one eye-frame "
            "(use find_tags for images that hold several)"
        )
    return tags.pop()
