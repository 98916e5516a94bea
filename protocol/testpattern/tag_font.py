"""A tiny built-in 5x7 bitmap font for the test pattern's human-readable "L"/"R" and frame number.

Pure numpy (protocol draws no text through OpenCV or GL). Only the glyphs the test pattern needs exist:
the digits, "L" and "R". `draw_text` scales the glyphs by whole source pixels mapped onto a box with
nearest-neighbour sampling, so the strokes stay crisp at any frame size.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

from protocol.errors import TagError

__all__ = ["GLYPH_COLS", "GLYPH_ROWS", "draw_text", "text_bitmap"]

GLYPH_COLS: Final = 5
GLYPH_ROWS: Final = 7

_GLYPHS: Final[dict[str, tuple[str, ...]]] = {
    "0": (".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."),
    "1": ("..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."),
    "2": (".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"),
    "3": ("#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."),
    "4": ("...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."),
    "5": ("#####", "#....", "####.", "....#", "....#", "#...#", ".###."),
    "6": ("..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."),
    "7": ("#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."),
    "8": (".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."),
    "9": (".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."),
    "L": ("#....", "#....", "#....", "#....", "#....", "#....", "#####"),
    "R": ("####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"),
}


def text_bitmap(text: str) -> NDArray[np.bool_]:
    """The text as a (7, 6 * len - 1) boolean bitmap (True = ink), one blank column between glyphs."""
    if not text:
        raise TagError("text_bitmap: empty text; expected at least one of 0-9, L, R")
    unknown = sorted({ch for ch in text if ch not in _GLYPHS})
    if unknown:
        raise TagError(f"text_bitmap: no glyph for {unknown!r}; the font has only {''.join(_GLYPHS)}")
    out = np.zeros((GLYPH_ROWS, (GLYPH_COLS + 1) * len(text) - 1), dtype=bool)
    for k, ch in enumerate(text):
        glyph = np.array([[c == "#" for c in row] for row in _GLYPHS[ch]], dtype=bool)
        out[:, k * (GLYPH_COLS + 1) : k * (GLYPH_COLS + 1) + GLYPH_COLS] = glyph
    return out


def draw_text(
    frame: NDArray[np.uint8],
    text: str,
    *,
    box_px: tuple[int, int, int, int],
    pixel_aspect: float,
    colour: tuple[int, int, int],
) -> None:
    """Draw `text` in place, as large as fits centred in `box_px` = (x0, y0, x1, y1), end-exclusive.

    `pixel_aspect` is the displayed width of one frame pixel over its height; a font pixel is drawn
    square as displayed.
    """
    bitmap = text_bitmap(text)
    x0, y0, x1, y1 = box_px
    rows, cols = bitmap.shape
    # Font pixel height in frame rows: the largest that fits both the box height and its width.
    unit_h = min((y1 - y0) / rows, (x1 - x0) * pixel_aspect / cols)
    unit_w = unit_h / pixel_aspect
    text_h, text_w = max(1, round(unit_h * rows)), max(1, round(unit_w * cols))
    ty0, tx0 = y0 + ((y1 - y0) - text_h) // 2, x0 + ((x1 - x0) - text_w) // 2
    src_rows = np.minimum((np.arange(text_h) * rows) // text_h, rows - 1)
    src_cols = np.minimum((np.arange(text_w) * cols) // text_w, cols - 1)
    ink = bitmap[src_rows[:, None], src_cols[None, :]]
    frame[ty0 : ty0 + text_h, tx0 : tx0 + text_w][ink] = colour
