"""The test-pattern generator: frames, code words, human-readable text, layout, helpers and refusals."""

from __future__ import annotations

import binascii
import re

import numpy as np
import pytest

from protocol.errors import ProtocolError, TagError
from protocol.testpattern import (
    COPY_BOXES,
    EYE_TINTS,
    INDEX_MAX,
    Eye,
    Tag,
    decode_tag,
    iter_stereo_frames,
    make_frame,
    make_stereo_frames,
    tag_grid,
)
from protocol.testpattern.tag_code import GRID_COLS, GRID_ROWS, read_word, structure_template
from protocol.testpattern.tag_font import text_bitmap

SIZES = [(768, 288), (320, 240), (160, 120), (768, 576), (1920, 1080)]


@pytest.mark.parametrize(("width", "height"), SIZES)
@pytest.mark.parametrize("eye", ["left", "right"])
@pytest.mark.parametrize("index", [0, 1, 2, 255, 256, 4097, 32768, 54321, INDEX_MAX])
def test_frame_decodes_to_its_own_eye_and_index(eye: Eye, index: int, width: int, height: int) -> None:
    frame = make_frame(eye=eye, index=index, width=width, height=height)
    assert frame.shape == (height, width, 3) and frame.dtype == np.uint8
    assert decode_tag(frame) == Tag(eye=eye, index=index, mirrored_h=False, mirrored_v=False)


def test_every_code_word_reads_back_and_all_differ() -> None:
    seen = set()
    for eye in ("left", "right"):
        for index in range(INDEX_MAX + 1):
            grid = tag_grid(eye, index)
            assert read_word(grid == 1) == (eye, index)
            seen.add(grid.tobytes())
    assert len(seen) == 2 * (INDEX_MAX + 1)


def test_code_word_follows_the_documented_layout() -> None:
    # Rebuilt from the module docstring with the standard library's CRC-CCITT (binascii.crc_hqx).
    cases: list[tuple[Eye, int]] = [("left", 0), ("right", 0), ("left", 12345), ("right", INDEX_MAX)]
    for eye, index in cases:
        payload = (0b1011001 << 17) | ((eye == "right") << 16) | index
        word = ((payload << 16) | binascii.crc_hqx(payload.to_bytes(3, "big"), 0xFFFF)) ^ 0x5DA31EC974
        grid = tag_grid(eye, index)
        bits = np.concatenate([grid[2, 2:22], grid[3, 2:22]])
        assert int("".join(map(str, bits)), 2) == word


def test_fixed_cells_follow_the_documented_ring() -> None:
    drawn = [
        "........................",
        ".######################.",
        ".#dddddddddddddddddddd..",
        ".#dddddddddddddddddddd#.",
        ".#.#.#.#.#.#.#.#.#.#.#..",
        "........................",
    ]
    symbol = {1: "#", 0: ".", -1: "d"}
    assert ["".join(symbol[int(v)] for v in row) for row in structure_template()] == drawn
    assert structure_template().shape == (GRID_ROWS, GRID_COLS)


def _box(frame: np.ndarray, box: tuple[float, float, float, float]) -> np.ndarray:
    h, w = frame.shape[:2]
    return frame[round(box[1] * h) : round(box[3] * h), round(box[0] * w) : round(box[2] * w)]


def _read_text(region: np.ndarray, n_chars: int) -> np.ndarray:
    """The ink of a text box resampled to the font's 7 x (6n - 1) grid at each font pixel's centre."""
    ink = np.all(region == 0, axis=2)
    rows, cols = np.nonzero(ink.any(axis=1))[0], np.nonzero(ink.any(axis=0))[0]
    ink = ink[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    grid_rows, grid_cols = 7, 6 * n_chars - 1
    ys = ((np.arange(grid_rows) + 0.5) * ink.shape[0] / grid_rows).astype(int)
    xs = ((np.arange(grid_cols) + 0.5) * ink.shape[1] / grid_cols).astype(int)
    return ink[ys[:, None], xs[None, :]]


@pytest.mark.parametrize(("width", "height"), [(768, 288), (320, 240), (160, 120)])
@pytest.mark.parametrize(("eye", "letter", "index"), [("left", "L", 42), ("right", "R", 60917)])
def test_frame_shows_the_eye_letter_and_the_frame_number(
    eye: Eye, letter: str, index: int, width: int, height: int
) -> None:
    frame = make_frame(eye=eye, index=index, width=width, height=height)
    np.testing.assert_array_equal(_read_text(_box(frame, (0.04, 0.33, 0.44, 0.67)), 1), text_bitmap(letter))
    number = _read_text(_box(frame, (0.56, 0.33, 0.96, 0.67)), 5)
    np.testing.assert_array_equal(number, text_bitmap(f"{index:05d}"))


def test_font_glyphs_are_all_different() -> None:
    glyphs = [text_bitmap(ch).tobytes() for ch in "0123456789LR"]
    assert len(set(glyphs)) == len(glyphs)


def test_eyes_have_visibly_different_backgrounds() -> None:
    left = make_frame(eye="left", index=7, width=320, height=240)
    right = make_frame(eye="right", index=7, width=320, height=240)
    at = (120, 3)  # left edge, half-way down: background only
    assert tuple(left[at]) == EYE_TINTS["left"] and tuple(right[at]) == EYE_TINTS["right"]
    l_rgb, r_rgb = left[at].astype(int), right[at].astype(int)
    assert l_rgb[0] - l_rgb[2] >= 60 and r_rgb[2] - r_rgb[0] >= 60  # red-ish left, blue-ish right
    # The background is light in every channel, so black cells and ink keep full contrast.
    assert min(*EYE_TINTS["left"], *EYE_TINTS["right"]) >= 140


@pytest.mark.parametrize(("width", "height"), [(768, 288), (320, 240), (160, 120)])
def test_centre_and_corners_are_left_to_the_background(width: int, height: int) -> None:
    frame = make_frame(eye="right", index=8888, width=width, height=height)
    tint = np.array(EYE_TINTS["right"], dtype=np.uint8)
    # Fixation spot: a disc of radius 3 % of the height, with room to spare.
    r = int(np.ceil(0.05 * height))
    centre = frame[height // 2 - r : height // 2 + r, width // 2 - r : width // 2 + r]
    assert np.all(centre == tint)
    # Photodiode patch: a square of 8 % of the height in each corner, with room to spare.
    s = int(np.ceil(0.1 * height))
    for corner in (frame[:s, :s], frame[:s, -s:], frame[-s:, :s], frame[-s:, -s:]):
        assert np.all(corner == tint)


def test_two_copies_of_the_grid_are_drawn_in_black_and_white() -> None:
    frame = make_frame(eye="left", index=321, width=480, height=240)
    expected = np.where(tag_grid("left", 321) == 1, 0, 255)
    for box in COPY_BOXES:
        copy = _box(frame, box)
        assert set(np.unique(copy)) == {0, 255}  # black and white cells only
        ys = ((np.arange(GRID_ROWS) + 0.5) * copy.shape[0] / GRID_ROWS).astype(int)
        xs = ((np.arange(GRID_COLS) + 0.5) * copy.shape[1] / GRID_COLS).astype(int)
        np.testing.assert_array_equal(copy[ys[:, None], xs[None, :], 0], expected)


def test_stereo_helpers_give_both_eyes_in_order() -> None:
    left, right = make_stereo_frames(3, 200, 150, start=10)
    assert left.shape == right.shape == (3, 150, 200, 3)
    for k in range(3):
        assert decode_tag(left[k]).eye == "left" and decode_tag(left[k]).index == 10 + k
        assert decode_tag(right[k]).eye == "right" and decode_tag(right[k]).index == 10 + k
    pairs = list(iter_stereo_frames(3, 200, 150, start=10))
    assert len(pairs) == 3
    for k, (frame_l, frame_r) in enumerate(pairs):
        np.testing.assert_array_equal(frame_l, left[k])
        np.testing.assert_array_equal(frame_r, right[k])
    empty_l, empty_r = make_stereo_frames(0, 200, 150)
    assert empty_l.shape == empty_r.shape == (0, 150, 200, 3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"eye": "both"}, "eye = 'both': expected one of left, right"),
        ({"index": -1}, "index = -1: expected an int in 0..65535"),
        ({"index": INDEX_MAX + 1}, "index = 65536: expected an int in 0..65535"),
        ({"index": True}, "index = True: expected an int in 0..65535"),
        ({"index": 1.0}, "index = 1.0: expected an int in 0..65535"),
        ({"width": 63}, "width = 63: expected an int in 64..16384 pixels"),
        ({"height": 47}, "height = 47: expected an int in 48..16384 pixels"),
        ({"height": 16385}, "height = 16385: expected an int in 48..16384 pixels"),
        ({"width": 320.0}, "width = 320.0: expected an int in 64..16384 pixels"),
    ],
)
def test_make_frame_refuses_bad_arguments(kwargs: dict[str, object], message: str) -> None:
    args: dict[str, object] = {"eye": "left", "index": 0, "width": 320, "height": 240, **kwargs}
    with pytest.raises(TagError, match=re.escape(message)):
        make_frame(**args)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("n", "start", "message"),
    [
        (-1, 0, "n = -1: expected an int >= 0 frames"),
        (2, INDEX_MAX, "index = 65536: expected an int in 0..65535"),
        (1, -3, "index = -3: expected an int in 0..65535"),
    ],
)
def test_stereo_helpers_refuse_bad_runs(n: int, start: int, message: str) -> None:
    with pytest.raises(TagError, match=re.escape(message)):
        make_stereo_frames(n, 320, 240, start=start)
    with pytest.raises(TagError, match=re.escape(message)):
        iter_stereo_frames(n, 320, 240, start=start)  # refused when called, not when first iterated


def test_tag_error_is_a_protocol_error() -> None:
    assert issubclass(TagError, ProtocolError)
