"""A misread is never accepted: corrupted tags, noise, blank and foreign images raise TagError."""

from __future__ import annotations

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.errors import TagError
from protocol.testpattern import COPY_BOXES, Eye, Tag, decode_tag, find_tags, make_frame

WIDTH, HEIGHT = 320, 240
DATA_CELLS = [(row, col) for row in (2, 3) for col in range(2, 22)]
FIXED_CELLS = [(1, 5), (2, 1), (4, 3), (4, 4), (2, 22), (3, 22), (0, 10), (5, 0)]


def _cell_slices(copy: int, row: int, col: int) -> tuple[slice, slice]:
    """Pixel rows and columns of cell (row, col) of a copy of the 6 x 24 grid, from the documented layout."""
    fx0, fy0, fx1, fy1 = COPY_BOXES[copy]
    x_edges = np.round(np.linspace(round(fx0 * WIDTH), round(fx1 * WIDTH), 25)).astype(int)
    y_edges = np.round(np.linspace(round(fy0 * HEIGHT), round(fy1 * HEIGHT), 7)).astype(int)
    return slice(y_edges[row], y_edges[row + 1]), slice(x_edges[col], x_edges[col + 1])


def _flip_cells(frame: np.ndarray, cells: list[tuple[int, int]], copies: tuple[int, ...] = (0, 1)) -> np.ndarray:
    out = frame.copy()
    for copy in copies:
        for row, col in cells:
            rows, cols = _cell_slices(copy, row, col)
            out[rows, cols] = 255 - out[rows, cols]  # cells are pure black or white: flips the colour
    return out


@settings(max_examples=400)
@given(
    index=st.integers(0, 0xFFFF),
    eye=st.sampled_from(["left", "right"]),
    cells=st.lists(st.sampled_from(DATA_CELLS), min_size=1, max_size=3, unique=True),
)
def test_up_to_three_wrong_data_cells_are_always_caught(eye: Eye, index: int, cells: list[tuple[int, int]]) -> None:
    frame = make_frame(eye=eye, index=index, width=WIDTH, height=HEIGHT)
    with pytest.raises(TagError, match=r"rejected: check value \(CRC-16\) or magic wrong \(2x\)"):
        decode_tag(_flip_cells(frame, cells))


@settings(max_examples=400)
@given(
    index=st.integers(0, 0xFFFF),
    cells=st.lists(st.sampled_from(DATA_CELLS), min_size=4, max_size=20, unique=True),
)
def test_many_wrong_data_cells_never_give_a_tag(index: int, cells: list[tuple[int, int]]) -> None:
    frame = make_frame(eye="right", index=index, width=WIDTH, height=HEIGHT)
    with pytest.raises(TagError, match="check value"):
        decode_tag(_flip_cells(frame, cells))


@pytest.mark.parametrize("copy", [0, 1])
def test_one_corrupted_copy_leaves_the_other(copy: int) -> None:
    frame = make_frame(eye="left", index=4660, width=WIDTH, height=HEIGHT)
    damaged = _flip_cells(frame, DATA_CELLS[:5], copies=(copy,))
    assert decode_tag(damaged) == Tag(eye="left", index=4660, mirrored_h=False, mirrored_v=False)
    assert len(find_tags(damaged)) == 1


@pytest.mark.parametrize("cell", FIXED_CELLS)
def test_a_wrong_fixed_cell_rejects_the_block(cell: tuple[int, int]) -> None:
    frame = make_frame(eye="left", index=100, width=WIDTH, height=HEIGHT)
    with pytest.raises(TagError, match="no valid test-pattern tag in a 320x240 image"):
        decode_tag(_flip_cells(frame, [cell]))


def test_a_grey_data_cell_is_refused_not_guessed() -> None:
    frame = make_frame(eye="right", index=5, width=WIDTH, height=HEIGHT)
    out = frame.copy()
    for copy in (0, 1):
        rows, cols = _cell_slices(copy, 2, 9)
        out[rows, cols] = 128
    with pytest.raises(TagError, match=r"a cell neither clearly dark nor clearly light \(2x\)"):
        decode_tag(out)


@pytest.mark.parametrize("shape", [(240, 320, 3), (576, 768, 3), (120, 160), (288, 768, 4)])
def test_random_noise_is_no_tag(shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(len(shape) * 1000 + shape[0])
    for _ in range(20):
        with pytest.raises(TagError, match="no (valid )?test-pattern tag"):
            decode_tag(rng.integers(0, 256, shape, dtype=np.uint8))
    # Blocky noise has long dark runs, so candidates are tried and refused.
    for _ in range(20):
        coarse = rng.integers(0, 2, (shape[0] // 8, shape[1] // 8), dtype=np.uint8) * 255
        blocks = np.kron(coarse, np.ones((8, 8), dtype=np.uint8))
        with pytest.raises(TagError, match="no (valid )?test-pattern tag"):
            decode_tag(blocks)


@pytest.mark.parametrize("value", [0, 16, 127, 128, 235, 255])
def test_uniform_image_is_no_tag(value: int) -> None:
    message = "decode_tag: no test-pattern tag in a 320x240 image: nothing looks like a tag's finder bar"
    with pytest.raises(TagError, match=re.escape(message)):
        decode_tag(np.full((HEIGHT, WIDTH, 3), value, dtype=np.uint8))


def test_cut_off_blocks_are_refused() -> None:
    frame = make_frame(eye="left", index=1, width=WIDTH, height=HEIGHT)
    with pytest.raises(TagError, match="no (valid )?test-pattern tag"):
        decode_tag(np.ascontiguousarray(frame[:, WIDTH // 3 :]))  # both copies lose their left end


def test_two_different_frames_in_one_image_are_refused_by_decode_tag() -> None:
    left = make_frame(eye="left", index=10, width=WIDTH, height=HEIGHT)
    right = make_frame(eye="right", index=11, width=WIDTH, height=HEIGHT)
    both = np.concatenate([left, right], axis=1)
    message = (
        "decode_tag: the 640x240 image holds disagreeing tags: left 10 (mirrored h=False, v=False), "
        "right 11 (mirrored h=False, v=False); expected one eye-frame (use find_tags"
    )
    with pytest.raises(TagError, match=re.escape(message)):
        decode_tag(both)
    assert sorted((r.eye, r.index) for r in find_tags(both)) == [("left", 10)] * 2 + [("right", 11)] * 2


@pytest.mark.parametrize(
    ("image", "message"),
    [
        ([[0, 255]], "decode_tag: expected a numpy array, got list"),
        (np.zeros((10, 10), dtype=np.float32), "decode_tag: image dtype float32: expected uint8"),
        (np.zeros((10, 10, 2), dtype=np.uint8), "shape (10, 10, 2): expected HxW gray, HxWx3 RGB or HxWx4"),
        (np.zeros((2, 10, 10, 3), dtype=np.uint8), "image shape (2, 10, 10, 3): expected HxW gray"),
    ],
)
def test_decode_refuses_what_is_not_an_image(image: object, message: str) -> None:
    with pytest.raises(TagError, match=re.escape(message)):
        decode_tag(image)  # type: ignore[arg-type]


@pytest.mark.parametrize("shape", [(0, 0, 3), (1, 1), (5, 40), (0, 100)])
def test_tiny_and_empty_images_are_no_tag(shape: tuple[int, ...]) -> None:
    with pytest.raises(TagError, match="nothing looks like a tag's finder bar"):
        decode_tag(np.zeros(shape, dtype=np.uint8))
