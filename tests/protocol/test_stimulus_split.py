"""The format's reading rules as code: eye streams by title, stored frames split into eye frames."""

from __future__ import annotations

import numpy as np
import pytest

from protocol.errors import StimulusFormatError
from protocol.stimulus import Layout, pick_eye_stream, split_stored


def _rgb(height: int, width: int) -> np.ndarray:
    # every pixel unique: row * 1000 + column in the first channel
    rows, cols = np.mgrid[0:height, 0:width]
    return np.stack([rows * 1000 + cols, rows, cols], axis=-1)


@pytest.mark.parametrize(
    ("titles", "eye", "index"),
    [
        (["left", "right"], "left", 0),
        (["right", "left"], "left", 1),
        ([" Right ", "LEFT"], "right", 0),
        (["Right eye", "Left eye"], "left", 1),  # a title naming the other eye than the order implies wins
        (["R", ""], "left", 1),  # one titled: the other stream is the other eye
        (["cam1-left", "cam2-right"], "left", 0),
        (["", ""], "right", 1),  # untitled: by position
        (["cam a", "cam b"], "left", 0),
        (["only"], None, 0),
    ],
)
def test_pick_eye_stream(titles: list[str], eye: str | None, index: int) -> None:
    assert pick_eye_stream(titles, eye) == index  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("titles", "eye", "message"),
    [
        (["left"], "right", r"1 video stream: a separate-eye file needs two \(titles: 'left'\)"),
        (["left", "Left eye", "right"], "left", "2 video streams are titled for the left eye"),
        (["only"], "left", "1 video stream: a separate-eye file needs two"),
        (["L", "", ""], "right", "only one of 3 video streams is titled for an eye"),
        ([], "left", "no video stream"),
    ],
)
def test_pick_eye_stream_refuses(titles: list[str], eye: str, message: str) -> None:
    with pytest.raises(StimulusFormatError, match=message):
        pick_eye_stream(titles, eye)  # type: ignore[arg-type]


def test_side_by_side_and_top_bottom_split_into_halves() -> None:
    stored = _rgb(4, 6)
    (left_eye, li, left), (right_eye, ri, right) = split_stored(
        Layout(kind="side-by-side"), swap_eyes=False, role="frames", stored_index=7, planes=(stored,)
    )
    assert (left_eye, li, right_eye, ri) == ("left", 7, "right", 7)
    assert np.array_equal(left[0], stored[:, :3]) and np.array_equal(right[0], stored[:, 3:])
    (top_eye, _, top), (_, _, bottom) = split_stored(
        Layout(kind="top-bottom"), swap_eyes=True, role="frames", stored_index=0, planes=(stored,)
    )
    assert top_eye == "right"  # swapped after splitting: the top half goes to the right eye
    assert np.array_equal(top[0], stored[:2]) and np.array_equal(bottom[0], stored[2:])


def test_row_interleaved_takes_alternate_rows_and_shares_420_chroma() -> None:
    y = np.arange(8 * 4, dtype=np.uint8).reshape(8, 4)
    u = np.full((4, 2), 7, np.uint8)
    pieces = split_stored(
        Layout(kind="row-interleaved", left_rows="odd"),
        swap_eyes=False,
        role="frames",
        stored_index=0,
        planes=(y, u, u),
    )
    (_, _, left), (_, _, right) = pieces
    assert np.array_equal(left[0], y[1::2]) and np.array_equal(right[0], y[0::2])
    assert left[1] is u and right[1] is u  # one chroma row per row pair: both eyes see it


def test_frame_sequential_alternates_from_the_first_eye() -> None:
    layout = Layout(kind="frame-sequential", first_eye="right")
    frames = [
        split_stored(layout, swap_eyes=False, role="frames", stored_index=k, planes=(_rgb(2, 2),))[0][:2]
        for k in range(4)
    ]
    assert frames == [("right", 0), ("left", 0), ("right", 1), ("left", 1)]


def test_separate_streams_keep_their_eye_and_refuse_other_roles() -> None:
    planes = (_rgb(2, 2),)
    assert split_stored(Layout(kind="separate"), swap_eyes=True, role="left", stored_index=3, planes=planes)[0][:2] == (
        "right",
        3,
    )
    with pytest.raises(StimulusFormatError, match="streams 'left' and 'right', not 'frames'"):
        split_stored(Layout(kind="separate"), swap_eyes=False, role="frames", stored_index=0, planes=planes)
