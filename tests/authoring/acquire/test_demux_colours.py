"""docs/animator.md's demux example keeps each eye's colours: `testpattern --codec ffv1` writes 4:4:4,
so after `demux` each eye's background, its black ink, and its background where the other eye has
ink are the test pattern's own colours (protocol.testpattern, what was drawn); 4:2:0 input is split
all the same with a one-line warning, and there the colours are mixed (the check can tell)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pytest

from authoring.cli import main
from authoring.media import open_movie
from protocol.testpattern import EYE_TINTS, iter_stereo_frames

FRAMES = 4
INK = (0, 0, 0)


def _demuxed(tmp_path: Path, *pix_fmt: str) -> list[tuple[np.ndarray, np.ndarray]]:
    made, stimuli = tmp_path / "made", tmp_path / "stimuli"
    argv = ["testpattern", "--catalog", str(made), "--id", "pal", "--layout", "row-interleaved", "--codec", "ffv1"]
    assert main([*argv, *pix_fmt, "--fps", "50", "--frames", str(FRAMES)]) == 0
    assert main(["demux", str(made / "pal.mkv"), "--catalog", str(stimuli), "--id", "pal-demuxed"]) == 0
    return list(open_movie("pal-demuxed", catalog=stimuli).pairs())


def _worst_error(pairs: list[tuple[np.ndarray, np.ndarray]]) -> float:
    """The largest difference of a median colour from the pattern's, over the eyes' regions."""
    worst = 0.0
    for (left, right), drawn in zip(pairs, iter_stereo_frames(FRAMES, 768, 288), strict=True):
        for eye, decoded, own, other in (("left", left, *drawn), ("right", right, *drawn[::-1])):
            tint = EYE_TINTS[eye]
            background = np.all(own == tint, axis=2)
            # where the other eye has ink: 4:2:0 would bleed its colour into this eye's background
            ghost = background & np.all(other == INK, axis=2)
            assert ghost.sum() > 100  # the eyes' tags and numbers differ: such pixels exist
            for colour, mask in ((tint, background), (INK, np.all(own == INK, axis=2)), (tint, ghost)):
                median = np.median(decoded[mask].astype(float), axis=0)
                worst = max(worst, float(np.abs(median - np.array(colour)).max()))
    return worst


def test_the_animator_pages_demux_example_keeps_each_eyes_colours(tmp_path: Path) -> None:
    assert _worst_error(_demuxed(tmp_path)) <= 4


def test_4_2_0_row_interleaved_input_is_split_with_a_one_line_warning(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.WARNING, logger="authoring.acquire.demux"):
        pairs = _demuxed(tmp_path, "--pix-fmt", "yuv420p")
    (warning,) = [r.getMessage() for r in caplog.records if r.name == "authoring.acquire.demux"]
    assert "yuv420p" in warning and "mixed" in warning and "\n" not in warning
    assert _worst_error(pairs) > 30  # both backgrounds come out purple


def test_a_pixel_format_the_codec_cannot_write_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["testpattern", "--catalog", str(tmp_path), "--codec", "mjpeg", "--pix-fmt", "yuv444p", "--frames", "1"]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'yuv444p' for codec 'mjpeg': expected yuvj420p" in err
