"""Find and read test-pattern tag blocks in an image (numpy only; the layout is in `protocol.testpattern`).

The search needs no knowledge of where the frame sits, how it was scaled or which way it is mirrored:

1. Luma (BT.601 weights) is thresholded at mid-grey (128), which separates black from white cells in
   full range and in limited range (16..235) alike. Where that finds no tag, the search is repeated
   once at half-way between the image's 1st and 99th luma percentiles (a dimmed or brightened image).
2. Every row is cut into runs of dark pixels. A run of at least `MIN_BAR_PX` that touches neither image
   edge is a piece of a candidate *bar*; runs in consecutive rows with the same ends (within 2 % of the
   length) form one candidate. The solid top row of a block's dark ring is such a bar; whatever else
   forms one (text strokes, photodiode patches, dark scenery) fails the checks below.
3. The bar's ends give the block's left and right edges. In the ring column at each end the dark run
   through the bar is measured: the solid column's run spans the whole ring height (4 cells), the clock
   column's only the bar (1 cell). The long one gives the block's top and bottom edges, its side says
   whether the image is mirrored left-right, and whether the bar is its upper or lower end says whether
   it is mirrored top-bottom.
4. The 6 x 24 cells (quiet ring included) are sampled at 3 x 3 points inside each cell and averaged;
   the grid is un-mirrored; the cells' own dark and light means set the threshold. The block is accepted
   only if the contrast is high, every fixed cell (quiet ring, solid sides, clock tracks) is right,
   every data cell is clearly dark or light, and the magic and CRC-16 check out.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from protocol.errors import TagError
from protocol.testpattern.tag_code import (
    GRID_COLS,
    GRID_ROWS,
    RING_COLS,
    RING_ROWS,
    Eye,
    read_word,
    structure_template,
)

__all__ = ["MIN_BAR_PX", "BlockReading", "find_blocks", "luma"]

MIN_BAR_PX: Final = 33  # a bar of 22 cells, 1.5 px each: the smallest block worth a try
THRESHOLD: Final = 128
MIN_CONTRAST: Final = 64  # light-cell mean minus dark-cell mean, in 8-bit levels
MIN_MARGIN: Final = 0.15  # every cell's distance from the threshold, as a fraction of the contrast
MAX_CANDIDATES: Final = 256
_SAMPLE_AT: Final = np.array([0.3, 0.5, 0.7])
_LUMA_WEIGHTS: Final = np.array([0.299, 0.587, 0.114], dtype=np.float32)
Bar = tuple[float, float, int, int]  # a bar candidate: x_start, x_end (pixel edges), first_row, last_row


@dataclass(frozen=True, slots=True, kw_only=True)
class BlockReading:
    """One tag block read from an image: what it says, how it is mirrored, where its dark ring lies.

    The box (`x0`, `y0`, `x1`, `y1`, end-exclusive, in pixels of the image given) is the dark ring's,
    without the quiet ring.
    """

    eye: Eye
    index: int
    mirrored_h: bool
    mirrored_v: bool
    x0: float
    y0: float
    x1: float
    y1: float


def luma(image: NDArray[np.generic]) -> NDArray[np.float32]:
    """Luma (BT.601 weights, 0..255) of an HxW gray or HxWx3 RGB (HxWx4 RGBA: alpha ignored) uint8 image."""
    if not isinstance(image, np.ndarray):
        raise TagError(f"decode_tag: expected a numpy array, got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise TagError(f"decode_tag: image dtype {image.dtype}: expected uint8")
    if image.ndim == 2:
        return image.astype(np.float32)
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise TagError(f"decode_tag: image shape {image.shape}: expected HxW gray, HxWx3 RGB or HxWx4 RGBA")
    y: NDArray[np.float32] = image[..., :3].astype(np.float32) @ _LUMA_WEIGHTS
    return y


def _long_runs(dark: NDArray[np.bool_]) -> tuple[list[int], list[int], list[int]]:
    """Rows, starts and ends of the dark runs of at least MIN_BAR_PX that touch no image edge."""
    h, w = dark.shape
    if h < 2 or w < MIN_BAR_PX + 2:
        return [], [], []
    # A run of >= 33 px holds a whole aligned block of 16 dark pixels: only rows with one are scanned,
    # which keeps noisy images (short runs everywhere) cheap.
    blocks = np.zeros((h, -(-w // 16) * 16), dtype=bool)
    blocks[:, :w] = dark
    whole = np.all(blocks.reshape(h, -1, 16), axis=2)
    rows = np.flatnonzero(np.any(whole, axis=1))
    if rows.size == 0:
        return [], [], []
    sub = dark[rows]
    change = np.flatnonzero(sub[:, 1:] != sub[:, :-1])  # a change between pixels c and c + 1
    if change.size < 2:
        return [], [], []
    row, col = change // (w - 1), change % (w - 1)
    rising = sub[row, col + 1]
    # A run is a rising change followed, in the same row, by a falling one.
    pair = rising[:-1] & ~rising[1:] & (row[:-1] == row[1:]) & (col[1:] - col[:-1] >= MIN_BAR_PX)
    first = np.nonzero(pair)[0]
    return rows[row[first]].tolist(), (col[first] + 1).tolist(), (col[first + 1] + 1).tolist()


def _bar_candidates(dark: NDArray[np.bool_]) -> list[Bar]:
    """Candidate bars as (x_start, x_end, first_row, last_row), longest first."""
    groups: list[list[int]] = []  # [start, end, first_row, last_row, sum_start, sum_end, n_rows]
    open_groups: list[list[int]] = []
    for r, s, e in zip(*_long_runs(dark), strict=True):
        tol = max(2, (e - s) // 50)
        open_groups = [g for g in open_groups if g[3] >= r - 2]
        for g in open_groups:
            if g[3] < r and abs(g[0] - s) <= tol and abs(g[1] - e) <= tol:
                g[0], g[1], g[3], g[4], g[5], g[6] = s, e, r, g[4] + s, g[5] + e, g[6] + 1
                break
        else:
            g = [s, e, r, r, s, e, 1]
            groups.append(g)
            open_groups.append(g)
    bars = [(ss / n, se / n, r0, r1) for _, _, r0, r1, ss, se, n in groups if n >= 2]  # a bar is a cell tall
    bars.sort(key=lambda b: b[0] - b[1])
    return bars[:MAX_CANDIDATES]


def _dark_run_through(profile: NDArray[np.float32], row: int, threshold: float) -> tuple[int, int]:
    """The [start, end) of the dark run of `profile` that contains `row` (empty if `row` is light)."""
    dark = profile < threshold
    if not dark[row]:
        return row, row
    light_above = np.nonzero(~dark[:row])[0]
    light_below = np.nonzero(~dark[row:])[0]
    start = int(light_above[-1]) + 1 if light_above.size else 0
    end = row + int(light_below[0]) if light_below.size else dark.size
    return start, end


def _column_profile(y: NDArray[np.float32], x_a: float, x_b: float) -> NDArray[np.float32]:
    lo = int(np.floor(x_a))
    hi = max(lo + 1, int(np.ceil(x_b)))
    profile: NDArray[np.float32] = y[:, lo:hi].mean(axis=1)
    return profile


def _quiet_beside(y: NDArray[np.float32], bar: Bar, threshold: float) -> bool:
    """Whether the row half a bar's thickness above or below the bar is light all along it."""
    x0, x1, r0, r1 = bar
    half = max(1, (r1 - r0 + 1) // 2)
    segment = slice(int(x0), int(np.ceil(x1)))
    rows = [r for r in (r0 - half, r1 + half) if 0 <= r < y.shape[0]]
    return any(bool(np.all(y[r, segment] >= threshold)) for r in rows)


def _read_block(y: NDArray[np.float32], bar: Bar, threshold: float) -> BlockReading | str:
    """Read the block whose solid bar is `bar`; a short reason string where it is no valid block."""
    h, w = y.shape
    x0, x1, r0, r1 = bar
    if not _quiet_beside(y, bar, threshold):
        return "no quiet ring beside the bar"
    ux = (x1 - x0) / RING_COLS
    # The ring spans 4 cells; look 8 bar thicknesses either way so that a 2x squeeze still fits.
    reach = 8 * (r1 - r0 + 1)
    top, bottom = max(0, r0 - reach), min(h, r1 + reach + 1)
    window = y[top:bottom]
    bar_row = (r0 + r1) // 2 - top
    left = _dark_run_through(_column_profile(window, x0 + 0.3 * ux, x0 + 0.7 * ux), bar_row, threshold)
    right = _dark_run_through(_column_profile(window, x1 - 0.7 * ux, x1 - 0.3 * ux), bar_row, threshold)
    left, right = (left[0] + top, left[1] + top), (right[0] + top, right[1] + top)
    bar_row += top
    len_l, len_r = left[1] - left[0], right[1] - right[0]
    mirrored_h = len_r > len_l
    (y0, y1), short = (right, len_l) if mirrored_h else (left, len_r)
    if short < 1 or not 2.5 * short <= y1 - y0 <= 6.5 * short:
        return "no solid ring column at either end of the bar"
    uy = (y1 - y0) / RING_ROWS
    mirrored_v = bar_row > (y0 + y1) / 2
    if x0 - ux < 0 or x1 + ux > w or y0 - uy < 0 or y1 + uy > h:
        return "quiet ring outside the image"
    xs = (x0 + (np.arange(GRID_COLS)[:, None] - 1 + _SAMPLE_AT) * ux).astype(np.intp).ravel()
    ys = (y0 + (np.arange(GRID_ROWS)[:, None] - 1 + _SAMPLE_AT) * uy).astype(np.intp).ravel()
    samples = y[np.clip(ys, 0, h - 1)[:, None], np.clip(xs, 0, w - 1)[None, :]].astype(np.float64)
    cells = samples.reshape(GRID_ROWS, _SAMPLE_AT.size, GRID_COLS, _SAMPLE_AT.size).mean(axis=(1, 3))
    if mirrored_h:
        cells = cells[:, ::-1]
    if mirrored_v:
        cells = cells[::-1, :]
    template = structure_template()
    dark_mean, light_mean = cells[template == 1].mean(), cells[template == 0].mean()
    contrast = light_mean - dark_mean
    if contrast < MIN_CONTRAST:
        return "too little contrast between dark and light cells"
    cut = (dark_mean + light_mean) / 2
    dark = cells < cut
    fixed = template >= 0
    if np.any(dark[fixed] != (template[fixed] == 1)):
        return "fixed cells (quiet ring, solid sides, clock tracks) wrong"
    if np.min(np.abs(cells - cut)) < MIN_MARGIN * contrast:
        return "a cell neither clearly dark nor clearly light"
    word = read_word(dark)
    if word is None:
        return "check value (CRC-16) or magic wrong"
    return BlockReading(
        eye=word[0], index=word[1], mirrored_h=mirrored_h, mirrored_v=mirrored_v,
        x0=x0, y0=float(y0), x1=x1, y1=float(y1),
    )  # fmt: skip


def find_blocks(image: NDArray[np.generic]) -> tuple[list[BlockReading], list[str]]:
    """Every valid tag block in the image, and the reasons the other candidates were rejected."""
    y = luma(image)
    readings: list[BlockReading] = []
    reasons: list[str] = []
    for threshold in _thresholds(y):
        for bar in _bar_candidates(y < threshold):
            result = _read_block(y, bar, threshold)
            if isinstance(result, str):
                reasons.append(result)
            elif not any(_same_block(result, r) for r in readings):
                readings.append(result)
        if readings:
            break
    return readings, reasons


def _thresholds(y: NDArray[np.float32]) -> Iterator[float]:
    """Mid-grey first; then, for a dimmed or brightened image, half-way between its darks and lights."""
    yield float(THRESHOLD)
    if y.size:  # only computed when mid-grey found nothing
        low, high = np.percentile(y[::4, ::4], [1, 99])
        own = float(low + high) / 2
        if high - low >= MIN_CONTRAST and abs(own - THRESHOLD) >= 16:
            yield own


def _same_block(a: BlockReading, b: BlockReading) -> bool:
    """Two readings of one block (two bar candidates can come from one bar split by a noisy row)."""
    return abs(a.x0 - b.x0) < 2 and abs(a.y0 - b.y0) < 2 and a.eye == b.eye and a.index == b.index
