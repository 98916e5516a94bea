"""authoring's reader of recorded stereo movies: every layout, each eye its own frame, foreign movies
probed, damaged files refused with the file named, random access for tracking."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from authoring.errors import MovieError
from authoring.export import Encoding, write_stimulus
from authoring.media import open_movie
from protocol.stimulus import Layout
from protocol.testpattern import decode_tag, iter_stereo_frames

WIDTH, HEIGHT, FRAMES = 192, 144, 6
LAYOUTS = [
    Layout(kind="separate"),
    Layout(kind="side-by-side"),
    Layout(kind="top-bottom"),
    Layout(kind="row-interleaved", left_rows="odd"),
    Layout(kind="frame-sequential", first_eye="right"),
    Layout(kind="image-folders"),
]


def _pairs() -> list[tuple[np.ndarray, np.ndarray]]:
    return list(iter_stereo_frames(FRAMES, WIDTH, HEIGHT))


def _write(folder: Path, stimulus_id: str, layout: Layout, *, manifest: bool = True, swap: bool = False) -> None:
    pairs = _pairs()
    # 4:4:4 keeps row-interleaved eyes apart; the other layouts are read back in the default M-JPEG too
    encoding = Encoding(codec="ffv1", pix_fmt="yuv444p") if layout.kind == "row-interleaved" else None
    write_stimulus(folder, stimulus_id, [p[0] for p in pairs], [p[1] for p in pairs], fps=25, layout=layout,
                   encoding=encoding, swap_eyes=swap, manifest=manifest, catalog=folder if manifest else None)  # fmt: skip


@pytest.mark.parametrize("layout", LAYOUTS, ids=[layout.kind for layout in LAYOUTS])
def test_every_layout_reads_back_each_eye_its_own_frames(tmp_path: Path, layout: Layout) -> None:
    _write(tmp_path, "s", layout)
    movie = open_movie("s", catalog=tmp_path)
    assert (movie.info.frame_count, movie.info.eye_size, movie.info.fps) == (FRAMES, (WIDTH, HEIGHT), 25)
    pairs = list(movie.pairs())
    assert len(pairs) == FRAMES
    for k, (left, right) in enumerate(pairs):
        assert left.shape == (HEIGHT, WIDTH, 3) and left.dtype == np.uint8
        assert (decode_tag(left).eye, decode_tag(left).index) == ("left", k)
        assert (decode_tag(right).eye, decode_tag(right).index) == ("right", k)
    expected = _pairs()
    assert np.median(np.abs(pairs[3][0].astype(int) - expected[3][0])) <= 2  # colours read with the manifest's matrix


def test_a_stimulus_stored_swapped_is_shown_the_right_way_round(tmp_path: Path) -> None:
    _write(tmp_path, "s", Layout(kind="side-by-side"), swap=True)
    left, right = next(open_movie("s", catalog=tmp_path).pairs())
    assert (decode_tag(left).eye, decode_tag(right).eye) == ("left", "right")


def test_a_foreign_movie_is_probed_and_read_in_the_layout_given(tmp_path: Path) -> None:
    _write(tmp_path, "film", Layout(kind="top-bottom"), manifest=False)
    movie = open_movie(tmp_path / "film.mkv", layout="top-bottom")
    assert movie.info.frame_count == FRAMES and movie.info.eye_size == (WIDTH, HEIGHT) and movie.info.codec == "mjpeg"
    assert movie.info.color_range == "full"  # M-JPEG's yuvj420p
    left, right = list(movie.pairs(2, 4))[1]
    assert (decode_tag(left).index, decode_tag(right).eye) == (3, "right")
    swapped_left, swapped_right = next(open_movie(tmp_path / "film.mkv", layout="top-bottom", swap_eyes=True).pairs())
    assert (decode_tag(swapped_left).eye, decode_tag(swapped_right).eye) == (
        "right",
        "left",
    )  # told it is stored swapped


def test_gray_frames_come_in_any_order_for_tracking(tmp_path: Path) -> None:
    _write(tmp_path, "s", Layout(kind="separate"))
    movie = open_movie(tmp_path / "s.stim.toml")
    try:
        assert movie.frame_range == (0, FRAMES - 1)
        order = [4, 1, 5, 0, 2]
        for frame in order:
            gray = movie.gray(frame, "right")
            assert gray.shape == (HEIGHT, WIDTH) and gray.dtype == np.uint8
            assert decode_tag(np.repeat(gray[..., None], 3, axis=2)).index == frame
        with pytest.raises(MovieError, match=r"frame 6: expected 0..5"):
            movie.gray(6, "left")
    finally:
        movie.close()


def test_missing_truncated_and_unknown_movies_are_refused_naming_them(tmp_path: Path) -> None:
    with pytest.raises(MovieError, match=r"no such file '.*nothing.mkv'"):
        open_movie(tmp_path / "nothing.mkv", layout="side-by-side")
    _write(tmp_path, "s", Layout(kind="separate"))
    with pytest.raises(MovieError, match="no stimulus with id 'other'; known ids: s"):
        open_movie("other", catalog=tmp_path)
    media = tmp_path / "s.mkv"
    data = media.read_bytes()
    media.write_bytes(data[: len(data) // 2])
    movie = open_movie("s", catalog=tmp_path)  # the manifest promises 6 frames
    with pytest.raises(MovieError, match=r"truncated: \d stereo pairs decoded, 6 expected"):
        list(movie.pairs())
    (tmp_path / "junk.mkv").write_bytes(b"not a movie at all" * 100)
    with pytest.raises(MovieError, match="junk.mkv"):
        open_movie(tmp_path / "junk.mkv", layout="side-by-side")


def test_frames_out_of_range_are_refused(tmp_path: Path) -> None:
    _write(tmp_path, "s", Layout(kind="separate"))
    movie = open_movie("s", catalog=tmp_path)
    with pytest.raises(MovieError, match="frames 2:9: expected a range within 0:6"):
        movie.pairs(2, 9)
