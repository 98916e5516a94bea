"""The inverted display transfer as the buffer pass samples it: ENTRIES - 1 cells per channel.

Where some eye's transfer is a measured response (presenter/rig/colour.py), the pass inverts every
eye's transfer from a texture rather than bisecting the measured rows (llvmpipe runs every step of a
search for every pixel). The table is indexed by u = sqrt(sqrt(x)), which spaces it where the inverse
of a gamma-like response is steepest (near black: code = x^(1/gamma) is u^(4/gamma) there, smooth
for gamma <= 4). Cell i spans u from i / (ENTRIES - 1) to (i + 1) / (ENTRIES - 1) and is one RGBA
texel: (code at its start, t_bend, code at the bend, code at its end), t_bend the place (0..1 of
the cell) of the measured row inside it, if any (1: none). The pass interpolates linearly from the
start to the bend and from the bend to the end, so a measured row's kink is kept exactly; `sample`
is the same in numpy.

`table_error(codes, luminance)` is the largest difference between `sample` and the exact inverse
(the measured table's own linear interpolation, inverted), over every measured row and 8 points per
cell, as a share of full scale; `TOLERANCE` (1 code of 16 bits) is what a response must stay within
(`presenter.gpu.calibration` refuses it otherwise: rows closer together than a cell, where the
table keeps one bend of the two).
"""

from __future__ import annotations

import numpy as np

__all__ = ["ENTRIES", "TOLERANCE", "gamma_table", "response_table", "sample", "table_error"]

ENTRIES = 16384  # the widest texture GL 4 drivers must offer (llvmpipe's limit); ENTRIES - 1 cells
TOLERANCE = 1.0 / 65535.0
_CHECKS_PER_CELL = 8
_NODES = np.linspace(0.0, 1.0, ENTRIES)


def response_table(codes: np.ndarray, luminance: np.ndarray) -> np.ndarray:
    """(ENTRIES, 3, 4): per cell and channel (code at start, t_bend, code at bend, code at end) of
    the inverse of `codes` (N,) -> normalised `luminance` (N, 3); the last entry repeats the end."""
    table = np.empty((ENTRIES, 3, 4))
    cells = ENTRIES - 1
    for c in range(3):
        at_nodes = np.interp(_NODES**4, luminance[:, c], codes)
        table[:, c, 0] = at_nodes
        table[:-1, c, 3] = at_nodes[1:]
        table[-1, c, 3] = at_nodes[-1]
        table[:, c, 1], table[:, c, 2] = 1.0, table[:, c, 3]
        bends = np.sqrt(np.sqrt(luminance[1:-1, c])) * cells  # the inner rows' places, in cells
        cell = np.minimum(bends.astype(int), cells - 1)
        first = np.ones(len(bends), bool)  # the first row of each cell makes its bend
        first[1:] = cell[1:] != cell[:-1]
        table[cell[first], c, 1] = bends[first] - cell[first]
        table[cell[first], c, 2] = codes[1:-1][first]
    return table


def gamma_table(gamma: tuple[float, float, float]) -> np.ndarray:
    """(ENTRIES, 3, 4): the same for x^(1/gamma) per channel (no bends)."""
    table = np.empty((ENTRIES, 3, 4))
    for c, g in enumerate(gamma):
        at_nodes = _NODES ** (4.0 / g)
        table[:, c, 0] = at_nodes
        table[:-1, c, 3] = at_nodes[1:]
        table[-1, c, 3] = 1.0
        table[:, c, 1], table[:, c, 2] = 1.0, table[:, c, 3]
    return table


def sample(table: np.ndarray, x: np.ndarray, channel: int) -> np.ndarray:
    """The code for linear light `x` (in [0, 1]) of `channel`, as buffer.frag.glsl's `table_code`."""
    position = np.sqrt(np.sqrt(x)) * (ENTRIES - 1)
    index = np.minimum(position.astype(int), ENTRIES - 2)
    t = position - index
    start, bend_t, bend, end = (table[index, channel, k] for k in range(4))
    before = start + (bend - start) * np.divide(t, bend_t, out=np.zeros_like(t), where=bend_t > 0)
    after = bend + (end - bend) * (t - bend_t) / np.maximum(1.0 - bend_t, 1e-30)
    code: np.ndarray = np.where(t < bend_t, before, after)
    return code


def table_error(codes: np.ndarray, luminance: np.ndarray) -> float:
    """The largest |sample - exact| of `response_table(codes, luminance)`, a share of full scale."""
    table = response_table(codes, luminance)
    dense = np.linspace(0.0, 1.0, (ENTRIES - 1) * _CHECKS_PER_CELL + 1) ** 4
    worst = 0.0
    for c in range(3):
        x = np.unique(np.concatenate([dense, luminance[:, c]]))
        exact = np.interp(x, luminance[:, c], codes)
        worst = max(worst, float(np.abs(sample(table, x, c) - exact).max()))
    return worst
