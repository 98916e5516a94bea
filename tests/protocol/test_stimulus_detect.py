"""Detecting a foreign movie's layout: StereoMode first, then file-name hints, then eye titles; half or full by aspect."""

from __future__ import annotations

from fractions import Fraction

import pytest

from protocol.errors import StimulusFormatError
from protocol.stimulus import Layout, MovieFacts, detect_layout, eye_of_title, eye_streams


def _facts(name: str = "movie.mkv", *, titles: tuple[str, ...] = ("",), mode: str | None = None,
           size: tuple[int, int] = (1920, 1080), sar: Fraction = Fraction(1)) -> MovieFacts:  # fmt: skip
    return MovieFacts(
        name=name, video_titles=titles, stereo_mode=mode, width=size[0], height=size[1], sample_aspect=sar
    )


@pytest.mark.parametrize(
    ("mode", "layout", "swap"),
    [
        ("left_right", Layout(kind="side-by-side"), False),
        ("right_left", Layout(kind="side-by-side"), True),
        ("top_bottom", Layout(kind="top-bottom"), False),
        ("bottom_top", Layout(kind="top-bottom"), True),
        ("row_interleaved_lr", Layout(kind="row-interleaved", left_rows="even"), False),
        ("row_interleaved_rl", Layout(kind="row-interleaved", left_rows="odd"), False),
        ("block_lr", Layout(kind="frame-sequential", first_eye="left"), False),
        ("block_rl", Layout(kind="frame-sequential", first_eye="right"), False),
    ],
)
def test_matroska_stereo_mode_comes_first(mode: str, layout: Layout, swap: bool) -> None:
    found = detect_layout(_facts("film-tb.mkv", mode=mode))  # the mode wins over a contradicting name
    assert (found.layout, found.swap_eyes) == (layout, swap)
    assert found.reasons[0] == f"Matroska StereoMode is {mode!r}"


def test_side_by_side_is_half_or_full_by_the_frames_aspect() -> None:
    half = detect_layout(_facts(mode="left_right", size=(1920, 1080)))
    assert half.display_aspect == Fraction(16, 9) and "half width" in half.reasons[1]
    full = detect_layout(_facts(mode="left_right", size=(3840, 1080)))
    assert full.display_aspect is None and "full size eyes" in full.reasons[1]
    half_tb = detect_layout(_facts(mode="top_bottom", size=(1920, 1080)))
    assert half_tb.display_aspect == Fraction(16, 9)
    assert detect_layout(_facts(mode="top_bottom", size=(1920, 2160))).display_aspect is None
    pal = detect_layout(_facts(mode="row_interleaved_lr", size=(768, 576)))
    assert pal.display_aspect == Fraction(4, 3)  # each field is shown at the frame's aspect


@pytest.mark.parametrize(
    ("name", "kind", "swap", "aspect"),
    [
        ("grasp-sbs.mkv", "side-by-side", False, Fraction(16, 9)),
        ("grasp_LR.mp4", "side-by-side", False, Fraction(16, 9)),
        ("grasp.rl.mkv", "side-by-side", True, Fraction(16, 9)),
        ("grasp.full-sbs.mkv", "side-by-side", False, None),
        ("grasp-hsbs.mkv", "side-by-side", False, Fraction(16, 9)),
        ("grasp.tb.mkv", "top-bottom", False, Fraction(16, 9)),
        ("grasp-half-ou.mkv", "top-bottom", False, Fraction(16, 9)),
        ("grasp_bt.avi", "top-bottom", True, Fraction(16, 9)),
    ],
)
def test_file_name_hints(name: str, kind: str, swap: bool, aspect: Fraction | None) -> None:
    found = detect_layout(_facts(name))
    assert (found.layout.kind, found.swap_eyes, found.display_aspect) == (kind, swap, aspect)
    assert name in found.reasons[0]


def test_words_that_only_contain_a_hint_are_not_hints() -> None:
    with pytest.raises(StimulusFormatError, match="cannot tell the stereo layout of 'tablet-color.mkv'.*pass --layout"):
        detect_layout(_facts("tablet-color.mkv"))


def test_two_video_streams_are_separate_eyes_titled_or_in_order() -> None:
    found = detect_layout(_facts(titles=("Right eye", "Left eye")))
    assert found.layout.kind == "separate" and "left = video stream 1, right = video stream 0" in found.reasons[0]
    assert eye_streams(("", ""))[:2] == (0, 1)


@pytest.mark.parametrize(
    ("title", "eye"),
    [("left", "left"), ("Left eye", "left"), ("L", "left"), ("left_eye", "left"), ("eye: right", "right"),
     ("R", "right"), ("Right Camera", "right"), ("left-right", None), ("lr", None), ("", None), ("camera 2", None)],
)  # fmt: skip
def test_eye_titles(title: str, eye: str | None) -> None:
    assert eye_of_title(title) == eye


def test_unsupported_stereo_modes_are_refused_with_what_to_do() -> None:
    with pytest.raises(StimulusFormatError, match="StereoMode 'checkerboard_lr', which no output here shows"):
        detect_layout(_facts(mode="checkerboard_lr"))
