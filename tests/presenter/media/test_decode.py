"""The decoder: both eyes in parallel threads, bounded memory, clean stop, probing foreign movies."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from authoring.export import stimulus_digests
from presenter.errors import StimulusError
from presenter.gpu.preload import PreloadTask
from presenter.gpu.residency import Residency
from presenter.media import open_stimulus, probe, spec_from_manifest, spec_from_path
from presenter.media.decode import BATCH_FRAMES, QUEUE_FRAMES
from presenter.media.spec import StimulusSpec
from protocol.stimulus import Checksums, Media, read_manifest, write_manifest
from protocol.testpattern import decode_tag
from tests.presenter.media.conftest import Written


def _drain(decoder: object) -> list[tuple[str, int]]:
    taken = []
    while (frame := decoder.take(block=True)) is not None:  # type: ignore[attr-defined]
        taken.append((frame.eye, frame.index))
    return taken


def test_two_stream_stimuli_decode_each_eye_in_its_own_thread(written: Written) -> None:
    for name in ("separate", "two-files", "image-folders"):
        decoder = open_stimulus(spec_from_manifest(written.manifest(name)))
        assert sorted(t.name for t in decoder._threads) == [f"decode-{name}-left", f"decode-{name}-right"]
        taken = _drain(decoder)
        assert decoder.finished
        for eye in ("left", "right"):  # each eye in frame order, however the threads interleave
            assert [index for e, index in taken if e == eye] == list(range(written.frames))


def test_single_stream_layouts_use_one_thread(written: Written) -> None:
    decoder = open_stimulus(spec_from_manifest(written.manifest("frame-sequential")))
    assert [t.name for t in decoder._threads] == ["decode-frame-sequential-frames"]
    assert sorted(_drain(decoder)) == [(eye, k) for eye in ("left", "right") for k in range(written.frames)]


def test_close_stops_the_threads_mid_stream(written: Written) -> None:
    decoder = open_stimulus(spec_from_manifest(written.manifest("separate")))
    assert decoder.take(block=True) is not None
    decoder.close()
    assert not any(t.is_alive() for t in decoder._threads)
    assert not decoder.finished
    assert decoder._queue.maxsize * BATCH_FRAMES == QUEUE_FRAMES  # batches on the queue: frames in flight


@pytest.mark.gl
def test_sliced_preload_from_a_decoder(gl_ctx: object, written: Written) -> None:
    residency = Residency(gl_ctx, max_layers=2)
    task = PreloadTask(residency, open_stimulus(spec_from_manifest(written.manifest("two-files"))))
    frame_bytes = task.source.description.pixels.frame_bytes  # 160x120 4:2:0: 28800
    slices = 1
    while not task.step(max_bytes=3 * frame_bytes, block=True):
        slices += 1
    # 10 eye frames (288000 bytes) plus their arrays of 2, 2 and 1 layers per eye (288000 bytes), in
    # slices of at least 86400 bytes that stop after the frame that reaches it (at most 86400 more)
    assert 4 <= slices <= 7
    assert residency.get("two-files").description.frame_count == written.frames
    residency.release()


def test_foreign_movie_probe_counts_frames_and_picks_aspects(written: Written) -> None:
    probed = probe(spec_from_path(written.folder / "row-interleaved.mkv", layout="row-interleaved", left_rows="odd"))
    assert probed.stream_frames == written.frames
    assert probed.description.frame_count == written.frames and probed.description.fps == 25.0
    # the file says each eye's shape (the writer puts the manifest's 4:3 in Matroska's display size), and
    # the probe honours it over the pixel counts (a bare 160x240 frame of two fields would say 2:3)
    assert probed.description.display_aspect == pytest.approx(4 / 3)
    side = probe(spec_from_path(written.folder / "side-by-side.mkv", layout="side-by-side")).description
    assert (side.pixels.width, side.pixels.height, side.display_aspect) == (160, 120, pytest.approx(4 / 3))


def test_manifest_values_win_over_the_probe(written: Written) -> None:
    description = probe(spec_from_manifest(written.manifest("row-interleaved"))).description
    assert description.display_aspect == pytest.approx(4 / 3)
    assert (description.pixels.matrix, description.pixels.range) == ("bt601", "full")


def test_take_after_close_returns_none(written: Written) -> None:
    decoder = open_stimulus(spec_from_manifest(written.manifest("separate")))
    decoder.close()
    assert decoder.take(block=True) is None and not decoder.finished


def _count(spec: StimulusSpec) -> int:
    decoder = open_stimulus(spec)
    try:
        return len(_drain(decoder))
    finally:
        decoder.close()


def test_manifests_of_either_checksum_algorithm_are_verified(written: Written, tmp_path: Path) -> None:
    """New manifests carry xxh3-planes-v1; a sha256-planes-v1 manifest (the first version's) still loads,
    and a wrong digest in it is still caught."""
    source = read_manifest(written.manifest("separate"))
    assert source.checksums is not None and source.checksums.algorithm == "xxh3-planes-v1"
    assert _count(spec_from_manifest(written.manifest("separate"))) == 2 * written.frames
    digests = stimulus_digests(written.folder, source.layout, source.media, algorithm="sha256-planes-v1")
    old = replace(source, media=Media(file=str(written.folder / "separate.mkv")),
                  checksums=Checksums(algorithm="sha256-planes-v1", streams={k: tuple(v) for k, v in digests.items()}))  # fmt: skip
    write_manifest(tmp_path / "old.stim.toml", old)
    assert _count(spec_from_manifest(tmp_path / "old.stim.toml")) == 2 * written.frames
    bad = dict(digests)
    bad["right"] = [*digests["right"][:2], "0123456789abcdef", *digests["right"][3:]]
    write_manifest(tmp_path / "bad.stim.toml", replace(old, checksums=Checksums(algorithm="sha256-planes-v1",
                                                                                 streams={k: tuple(v) for k, v in bad.items()})))  # fmt: skip
    with pytest.raises(StimulusError, match="checksum mismatch: stream 'right' frame 2"):
        _count(spec_from_manifest(tmp_path / "bad.stim.toml"))


@pytest.mark.parametrize("name", ["separate", "two-files", "side-by-side", "frame-sequential", "image-folders", "x264"])
def test_a_frame_range_is_decoded_alone_each_eye_its_own_frame(written: Written, name: str) -> None:
    """What `snapshot` asks for: only frames 3..4, delivered as frames 0..1, checksums still checked."""
    decoder = open_stimulus(spec_from_manifest(written.manifest(name)), frames=range(3, 5))
    try:
        assert decoder.description.frame_count == 2
        got = []
        while (frame := decoder.take(block=True)) is not None:
            rgb = frame.planes[0] if len(frame.planes) == 1 else _rgb(frame.planes)
            tag = decode_tag(rgb)
            got.append((frame.eye, frame.index, tag.eye, tag.index))
        assert sorted(got) == [
            ("left", 0, "left", 3),
            ("left", 1, "left", 4),
            ("right", 0, "right", 3),
            ("right", 1, "right", 4),
        ]
        assert decoder.finished
    finally:
        decoder.close()


def _rgb(planes: tuple[np.ndarray, ...]) -> np.ndarray:
    """Y/U/V planes of an eye frame as RGB for the tag decoder (luma is what the tag is read from)."""
    y = planes[0]
    return np.repeat(y[..., None], 3, axis=2)


def test_a_frame_range_outside_the_stimulus_is_refused(written: Written) -> None:
    with pytest.raises(StimulusError, match=r"frames 4..5: expected consecutive frames within 0..4"):
        open_stimulus(spec_from_manifest(written.manifest("separate")), frames=range(4, 6))
