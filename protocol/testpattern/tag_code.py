"""The test-pattern tag's code: what bits a tag carries and where each cell of a tag block sits.

The layout itself is documented in `protocol.testpattern`'s module docstring; this module is its single
source of truth in code. A tag block is a grid of `GRID_ROWS x GRID_COLS` cells (quiet ring included);
cell value 1 is dark (black), 0 is light (white). `tag_grid` builds the grid for an eye and frame index,
`read_word` reads a canonical (un-mirrored) grid back, returning None for any grid that is not a valid
tag, so that a misread is reported, never accepted.
"""

from __future__ import annotations

from functools import cache
from typing import Final

import numpy as np
from numpy.typing import NDArray

from protocol.schema.stimulus_values import EYES, Eye  # the format's eyes: a tag names one of them

__all__ = [
    "DATA_BITS",
    "DATA_COLS",
    "DATA_ROWS",
    "EYES",
    "GRID_COLS",
    "GRID_ROWS",
    "INDEX_MAX",
    "MAGIC",
    "RING_COLS",
    "RING_ROWS",
    "WHITEN_MASK",
    "Eye",
    "crc16_ccitt",
    "data_mask",
    "encode_word",
    "read_word",
    "structure_template",
    "tag_grid",
]


INDEX_MAX: Final = 0xFFFF  # 16 index bits
MAGIC: Final = 0b1011001  # 7 fixed bits: a version mark and 2^-7 more protection against chance reads
WHITEN_MASK: Final = 0x5DA31EC974  # 40 bits XOR-ed onto the code word so that no index gives long runs

DATA_ROWS: Final = 2
DATA_COLS: Final = 20
DATA_BITS: Final = DATA_ROWS * DATA_COLS  # 24 payload bits + 16 CRC bits
RING_ROWS: Final = DATA_ROWS + 2  # the dark ring around the data cells
RING_COLS: Final = DATA_COLS + 2
GRID_ROWS: Final = RING_ROWS + 2  # plus the light quiet ring
GRID_COLS: Final = RING_COLS + 2


def crc16_ccitt(data: bytes) -> int:
    """CRC-16/CCITT-FALSE (polynomial 0x1021, initial value 0xFFFF, no reflection, no final XOR).

    Detects every error of 1, 2 or 3 bits and every burst of up to 16 bits in the 24-bit payload.
    """
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def encode_word(eye: Eye, index: int) -> int:
    """The 40-bit whitened code word: (magic:7 | eye:1 | index:16 | crc16:16) XOR WHITEN_MASK."""
    payload = (MAGIC << 17) | (EYES.index(eye) << 16) | index
    crc = crc16_ccitt(payload.to_bytes(3, "big"))
    return ((payload << 16) | crc) ^ WHITEN_MASK


@cache
def structure_template() -> NDArray[np.int8]:
    """The fixed cells of a canonical grid: 1 dark, 0 light, -1 a data cell (a read-only array).

    Quiet ring light; dark ring with a solid top row and a solid left column; its bottom row and right
    column are clock tracks that alternate dark/light starting dark at the solid corners.
    """
    grid = np.zeros((GRID_ROWS, GRID_COLS), dtype=np.int8)
    ring = grid[1:-1, 1:-1]
    ring[0, :] = 1
    ring[:, 0] = 1
    ring[-1, :] = (np.arange(RING_COLS) % 2 == 0).astype(np.int8)
    ring[:, -1] = (np.arange(RING_ROWS) % 2 == 0).astype(np.int8)
    ring[1:-1, 1:-1] = -1
    grid.setflags(write=False)
    return grid


@cache
def data_mask() -> NDArray[np.bool_]:
    """True where a canonical grid holds a data cell (a read-only array)."""
    mask = structure_template() < 0
    mask.setflags(write=False)
    return mask


def tag_grid(eye: Eye, index: int) -> NDArray[np.uint8]:
    """The canonical (un-mirrored) `GRID_ROWS x GRID_COLS` grid for one eye-frame: 1 dark, 0 light.

    Data bits fill the data cells row by row, most significant bit of the code word first.
    """
    word = encode_word(eye, index)
    bits = np.array([(word >> (DATA_BITS - 1 - k)) & 1 for k in range(DATA_BITS)], dtype=np.int8)
    grid = structure_template().copy()
    grid[data_mask()] = bits
    return grid.astype(np.uint8)


def read_word(dark: NDArray[np.bool_]) -> tuple[Eye, int] | None:
    """The eye and index of a canonical grid of dark/light cells, or None where it is no valid tag.

    Only the data cells are read; the caller checks the structure cells. None on a wrong check value
    or a wrong magic.
    """
    bits = dark[data_mask()]
    word = 0
    for bit in bits.tolist():
        word = (word << 1) | int(bit)
    word ^= WHITEN_MASK
    payload, crc = word >> 16, word & 0xFFFF
    if crc16_ccitt(payload.to_bytes(3, "big")) != crc or payload >> 17 != MAGIC:
        return None
    return EYES[(payload >> 16) & 1], payload & INDEX_MAX
