"""The foreign-layout writers: stored geometry checked pixel by pixel (FFV1 4:4:4), and atomic writes."""

from __future__ import annotations

import logging
from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path

import av
import cv2
import numpy as np
import pytest

from authoring.export import Encoding, write_stimulus
from protocol.stimulus import Layout, image_digest, read_manifest
from tests.authoring.test_stimfile_helpers import close, decode, decode_rgb, eye_frames, independent_digest

LEFT = eye_frames(3, seed=11)
RIGHT = eye_frames(3, seed=12)
LOSSLESS = Encoding(codec="ffv1", pix_fmt="yuv444p", color_range="full")
W, H = 64, 48


def test_the_eyes_differ_enough_to_catch_a_swap() -> None:
    assert not close(LEFT[0], RIGHT[0], atol=60)


def stored_rgb(folder: Path, stim_id: str) -> list[np.ndarray]:
    return decode_rgb(folder / f"{stim_id}.mkv")


def test_side_by_side(tmp_path: Path) -> None:
    manifest = write_stimulus(tmp_path, "sbs", LEFT, RIGHT, fps=25, layout="side-by-side", encoding=LOSSLESS).manifest
    frames = stored_rgb(tmp_path, "sbs")
    assert len(frames) == 3 and frames[0].shape == (H, 2 * W, 3)
    for stored, left, right in zip(frames, LEFT, RIGHT, strict=True):
        assert close(stored[:, :W], left) and close(stored[:, W:], right)
    assert manifest.stored_size == (2 * W, H) and manifest.roles == ("frames",)
    with av.open(str(tmp_path / "sbs.mkv")) as container:
        assert container.streams.video[0].metadata.get("stereo_mode") == "left_right"


def test_top_bottom(tmp_path: Path) -> None:
    write_stimulus(tmp_path, "tb", LEFT, RIGHT, fps=25, layout="top-bottom", encoding=LOSSLESS)
    frames = stored_rgb(tmp_path, "tb")
    assert frames[0].shape == (2 * H, W, 3)
    for stored, left, right in zip(frames, LEFT, RIGHT, strict=True):
        assert close(stored[:H], left) and close(stored[H:], right)
    with av.open(str(tmp_path / "tb.mkv")) as container:
        assert container.streams.video[0].metadata.get("stereo_mode") == "top_bottom"


@pytest.mark.parametrize(
    ("left_rows", "left_start", "mode"), [("even", 0, "row_interleaved_lr"), ("odd", 1, "row_interleaved_rl")]
)
def test_row_interleaved(tmp_path: Path, left_rows: str, left_start: int, mode: str) -> None:
    layout = Layout(kind="row-interleaved", left_rows=left_rows)  # type: ignore[arg-type]
    manifest = write_stimulus(tmp_path, "ri", LEFT, RIGHT, fps=25, layout=layout, encoding=LOSSLESS).manifest
    assert manifest.layout.left_rows == left_rows
    frames = stored_rgb(tmp_path, "ri")
    assert frames[0].shape == (2 * H, W, 3)
    for stored, left, right in zip(frames, LEFT, RIGHT, strict=True):
        assert close(stored[left_start::2], left) and close(stored[1 - left_start :: 2], right)
    with av.open(str(tmp_path / "ri.mkv")) as container:
        assert container.streams.video[0].metadata.get("stereo_mode") == mode


def test_row_interleaved_in_420_warns_about_chroma(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    layout = Layout(kind="row-interleaved", left_rows="even")
    with caplog.at_level(logging.WARNING, logger="authoring.export"):
        write_stimulus(tmp_path, "ri", LEFT, RIGHT, fps=25, layout=layout, encoding=Encoding(codec="mjpeg"))
    assert "4:2:0 chroma mixes the eyes" in caplog.text


@pytest.mark.parametrize("first_eye", ["left", "right"])
def test_frame_sequential(tmp_path: Path, first_eye: str) -> None:
    layout = Layout(kind="frame-sequential", first_eye=first_eye)  # type: ignore[arg-type]
    manifest = write_stimulus(tmp_path, "fs", LEFT, RIGHT, fps=25, layout=layout, encoding=LOSSLESS).manifest
    frames = stored_rgb(tmp_path, "fs")
    assert len(frames) == 6 and manifest.frame_count == 3 and manifest.stream_frames == 6
    assert manifest.checksums is not None and len(manifest.checksums.streams["frames"]) == 6
    first, second = (LEFT, RIGHT) if first_eye == "left" else (RIGHT, LEFT)
    for k in range(3):
        assert close(frames[2 * k], first[k]) and close(frames[2 * k + 1], second[k])
    with av.open(str(tmp_path / "fs.mkv")) as container:
        stream = container.streams.video[0]
        assert stream.average_rate == Fraction(50)  # two stored frames per stereo pair
        assert stream.metadata.get("stereo_mode") == ("block_lr" if first_eye == "left" else "block_rl")


def test_two_files(tmp_path: Path) -> None:
    written = write_stimulus(tmp_path, "two", LEFT, RIGHT, fps=25, two_files=True, encoding=LOSSLESS)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["two-left.mkv", "two-right.mkv", "two.stim.toml"]
    manifest = read_manifest(tmp_path / "two.stim.toml")
    assert (manifest.media.left, manifest.media.right, manifest.media.file) == ("two-left.mkv", "two-right.mkv", None)
    assert written.media == {"left": tmp_path / "two-left.mkv", "right": tmp_path / "two-right.mkv"}
    for eye, want in (("left", LEFT), ("right", RIGHT)):
        got = decode_rgb(tmp_path / f"two-{eye}.mkv")
        assert all(close(g, w) for g, w in zip(got, want, strict=True)) and len(got) == 3


def test_image_folders(tmp_path: Path) -> None:
    manifest = write_stimulus(tmp_path, "img", LEFT, RIGHT, fps=25, layout="image-folders").manifest
    assert (manifest.codec, manifest.color_range, manifest.media.left) == ("png", "full", "img-left")
    assert manifest.checksums is not None
    for eye, want in (("left", LEFT), ("right", RIGHT)):
        files = sorted((tmp_path / f"img-{eye}").iterdir())
        assert [p.name for p in files] == ["000000.png", "000001.png", "000002.png"]
        got = [cv2.cvtColor(cv2.imread(str(p), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB) for p in files]
        assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))  # PNG is lossless
        assert list(manifest.checksums.streams[eye]) == [image_digest(w) for w in want]


def test_manifest_checksums_match_the_stored_stream(tmp_path: Path) -> None:
    manifest = write_stimulus(tmp_path, "sbs", LEFT, RIGHT, fps=25, layout="side-by-side").manifest
    assert manifest.checksums is not None
    assert [independent_digest(f) for f in decode(tmp_path / "sbs.mkv")] == list(manifest.checksums.streams["frames"])


def failing(frames: list[np.ndarray], after: int) -> Iterator[np.ndarray]:
    for index, frame in enumerate(frames):
        if index == after:
            raise RuntimeError("renderer crashed")
        yield frame


ATOMIC_CASES = [
    ("separate", {}),
    ("two files", {"two_files": True}),
    ("side-by-side", {"layout": "side-by-side"}),
    ("frame-sequential", {"layout": Layout(kind="frame-sequential", first_eye="left")}),
    ("image folders", {"layout": "image-folders"}),
]


@pytest.mark.parametrize(("name", "options"), ATOMIC_CASES, ids=[c[0] for c in ATOMIC_CASES])
def test_a_failing_frame_iterator_leaves_nothing_behind(tmp_path: Path, name: str, options: dict[str, object]) -> None:
    catalog = tmp_path / "catalog"
    catalog.mkdir()
    with pytest.raises(RuntimeError, match="renderer crashed"):
        write_stimulus(tmp_path / "out", "clip", failing(LEFT, 2), RIGHT, fps=25, catalog=catalog, **options)  # type: ignore[arg-type]
    assert list((tmp_path / "out").iterdir()) == []
    assert list(catalog.iterdir()) == []


@pytest.mark.parametrize(("name", "options"), ATOMIC_CASES, ids=[c[0] for c in ATOMIC_CASES])
def test_a_failed_overwrite_keeps_the_old_stimulus(tmp_path: Path, name: str, options: dict[str, object]) -> None:
    write_stimulus(tmp_path, "clip", LEFT, RIGHT, fps=25, **options)  # type: ignore[arg-type]
    before = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    with pytest.raises(RuntimeError, match="renderer crashed"):
        write_stimulus(tmp_path, "clip", RIGHT, failing(LEFT, 1), fps=25, overwrite=True, **options)  # type: ignore[arg-type]
    after = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert after == before
    write_stimulus(tmp_path, "clip", RIGHT, LEFT, fps=25, overwrite=True, **options)  # type: ignore[arg-type]
    replaced = {p.relative_to(tmp_path): p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    assert replaced.keys() == before.keys() and replaced != before
