"""The canonical stimulus writer: two titled streams per codec, manifest fields, checksums, catalog."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import numpy as np
import pytest

from authoring.export import Encoding, ExportError, frame_planes, pick_video_stream, stimulus_digests, write_stimulus
from protocol.errors import StimulusFormatError
from protocol.stimulus import (
    ForeignEntry,
    Layout,
    ManifestEntry,
    Media,
    read_catalog,
    read_entry_manifest,
    read_manifest,
    verify_checksums,
)
from tests.authoring.test_stimfile_helpers import close, decode, decode_rgb, eye_frames, independent_digest

LEFT = eye_frames(3, seed=1)
RIGHT = eye_frames(3, seed=2)
CODECS = [("mjpeg", "yuvj420p", "full"), ("ffv1", "yuv420p", "limited"), ("h264", "yuv420p", "limited")]


@pytest.mark.parametrize(("codec", "pix_fmt", "color_range"), CODECS)
def test_each_codec_writes_two_titled_streams(tmp_path: Path, codec: str, pix_fmt: str, color_range: str) -> None:
    written = write_stimulus(
        tmp_path,
        "clip",
        LEFT,
        RIGHT,
        fps="30000/1001",
        encoding=Encoding(codec=codec),
        display_aspect="4/3",  # type: ignore[arg-type]
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.mkv", "clip.stim.toml"]
    manifest = read_manifest(tmp_path / "clip.stim.toml")
    assert manifest == written.manifest
    assert (manifest.id, manifest.layout, manifest.codec) == ("clip", Layout(kind="separate"), codec)
    assert manifest.frame_rate == Fraction(30000, 1001) and manifest.frame_count == 3
    assert manifest.eye_size == (64, 48) and manifest.display_aspect == Fraction(4, 3)
    assert (manifest.color_matrix, manifest.color_range) == ("bt601", color_range)
    assert manifest.provenance["tool"] == "mirrorstim.authoring.export"
    assert manifest.checksums is not None and manifest.checksums.algorithm == "xxh3-planes-v1"
    with av.open(str(tmp_path / "clip.mkv")) as container:
        streams = list(container.streams.video)
        assert [s.metadata.get("title") for s in streams] == ["left", "right"]
        assert {s.codec_context.name for s in streams} == {codec}
    for index, role in enumerate(("left", "right")):
        frames = decode(tmp_path / "clip.mkv", index)
        assert len(frames) == 3
        assert {f.format.name for f in frames} == {pix_fmt}
        assert {f.color_range for f in frames} == {2 if color_range == "full" else 1}
        assert [independent_digest(f) for f in frames] == list(manifest.checksums.streams[role])
    verify_checksums(
        manifest, {"left": list(manifest.checksums.streams["left"]), "right": list(manifest.checksums.streams["right"])}
    )


def test_checksums_differ_per_eye_and_detect_a_changed_frame(tmp_path: Path) -> None:
    manifest = write_stimulus(tmp_path, "a", LEFT, RIGHT, fps=25, encoding=Encoding(codec="ffv1")).manifest
    other = write_stimulus(
        tmp_path, "b", [LEFT[0], RIGHT[1], LEFT[2]], RIGHT, fps=25, encoding=Encoding(codec="ffv1")
    ).manifest
    assert manifest.checksums is not None and other.checksums is not None
    assert manifest.checksums.streams["left"] != manifest.checksums.streams["right"]
    left_a, left_b = manifest.checksums.streams["left"], other.checksums.streams["left"]
    assert [a == b for a, b in zip(left_a, left_b, strict=True)] == [True, False, True]


def yuv_of(rgb: tuple[int, int, int], matrix: str, full: bool) -> tuple[float, float, float]:
    kr, kb = (0.299, 0.114) if matrix == "bt601" else (0.2126, 0.0722)
    r, g, b = rgb
    y = kr * r + (1 - kr - kb) * g + kb * b
    cb, cr = (b - y) / (2 * (1 - kb)), (r - y) / (2 * (1 - kr))
    if full:
        return y, 128 + cb, 128 + cr
    return 16 + y * 219 / 255, 128 + cb * 224 / 255, 128 + cr * 224 / 255


@pytest.mark.parametrize("matrix", ["bt601", "bt709"])
@pytest.mark.parametrize("color_range", ["full", "limited"])
def test_colour_matrix_and_range_are_what_the_manifest_says(tmp_path: Path, matrix: str, color_range: str) -> None:
    colour = (200, 30, 90)
    flat = [np.full((16, 16, 3), colour, dtype=np.uint8)]
    enc = Encoding(codec="ffv1", pix_fmt="yuv444p", color_matrix=matrix, color_range=color_range)  # type: ignore[arg-type]
    manifest = write_stimulus(tmp_path, "flat", flat, flat, fps=25, encoding=enc).manifest
    assert (manifest.color_matrix, manifest.color_range) == (matrix, color_range)
    frame = decode(tmp_path / "flat.mkv")[0]
    got = [float(plane.mean()) for plane in frame_planes(frame)]
    want = yuv_of(colour, matrix, color_range == "full")
    assert np.allclose(got, want, atol=1.0), (got, want)
    assert frame.color_range == (2 if color_range == "full" else 1)


def test_display_aspect_sets_the_sample_aspect(tmp_path: Path) -> None:
    fields = eye_frames(2, 64, 32, seed=3)
    manifest = write_stimulus(tmp_path, "pal", fields, fields, fps=50, display_aspect=Fraction(4, 3)).manifest
    assert manifest.pixel_aspect == Fraction(2, 3)
    with av.open(str(tmp_path / "pal.mkv")) as container:
        assert container.streams.video[0].sample_aspect_ratio == Fraction(2, 3)
    square = write_stimulus(tmp_path, "sq", fields, fields, fps=50).manifest
    assert square.display_aspect == Fraction(2) and square.pixel_aspect == 1


def test_swap_eyes_stores_each_eye_in_the_other_stream(tmp_path: Path) -> None:
    enc = Encoding(codec="ffv1", pix_fmt="yuv444p", color_range="full")
    manifest = write_stimulus(tmp_path, "sw", LEFT, RIGHT, fps=25, encoding=enc, swap_eyes=True).manifest
    assert manifest.swap_eyes is True
    stored_left = decode_rgb(tmp_path / "sw.mkv", 0)
    assert all(close(got, want) for got, want in zip(stored_left, RIGHT, strict=True))
    assert not close(stored_left[0], LEFT[0], atol=50)


def test_adds_to_a_catalog_by_manifest_or_inline(tmp_path: Path) -> None:
    stimuli = tmp_path / "stimuli"
    write_stimulus(stimuli / "grasp", "grasp-01", LEFT, RIGHT, fps=25, catalog=stimuli)
    write_stimulus(
        stimuli / "foreign", "sbs", LEFT, RIGHT, fps=25, layout="side-by-side", manifest=False, catalog=stimuli
    )
    catalog = read_catalog(stimuli)
    entry = catalog.lookup("grasp-01")
    assert entry == ManifestEntry(id="grasp-01", manifest="grasp/grasp-01.stim.toml")
    assert read_entry_manifest(stimuli, entry).frame_count == 3
    foreign = catalog.lookup("sbs")
    assert isinstance(foreign, ForeignEntry)
    assert foreign.media.file == "foreign/sbs.mkv" and foreign.layout == Layout(kind="side-by-side")
    assert (foreign.frame_rate, foreign.frame_count, foreign.eye_size) == (Fraction(25), 3, (64, 48))
    assert not (stimuli / "foreign" / "sbs.stim.toml").exists()


def test_overwrite_must_be_asked_for(tmp_path: Path) -> None:
    write_stimulus(tmp_path, "a", LEFT, RIGHT, fps=25)
    before = (tmp_path / "a.mkv").read_bytes()
    with pytest.raises(
        ExportError, match=r"a\.mkv' exists: replace it with --overwrite \(overwrite=True from Python\)"
    ):
        write_stimulus(tmp_path, "a", RIGHT, LEFT, fps=25)
    assert (tmp_path / "a.mkv").read_bytes() == before
    write_stimulus(tmp_path, "a", RIGHT, LEFT, fps=25, overwrite=True)
    assert (tmp_path / "a.mkv").read_bytes() != before


def shaped(count: int, shape: tuple[int, ...], dtype: type = np.uint8) -> list[np.ndarray]:
    return [np.zeros(shape, dtype) for _ in range(count)]


REFUSALS: list[tuple[str, dict[str, object], type[Exception], str]] = [
    ("counts", {"right": RIGHT[:2]}, ExportError, "the right eye ended after 2 frames while the other eye has more"),
    ("no frames", {"left": [], "right": []}, ExportError, "no frames: expected at least one frame per eye"),
    (
        "dtype",
        {"left": shaped(3, (48, 64, 3), np.float32)},
        ExportError,
        r"left frame 0 is \(48, 64, 3\) float32: expected \(H, W, 3\) uint8",
    ),
    ("channels", {"right": shaped(3, (48, 64))}, ExportError, r"right frame 0 is \(48, 64\) uint8"),
    (
        "size change",
        {"left": [LEFT[0], np.zeros((48, 32, 3), np.uint8), LEFT[2]]},
        ExportError,
        r"left frame 1 has shape \(48, 32, 3\): expected \(48, 64, 3\)",
    ),
    (
        "pixel format",
        {"encoding": Encoding(codec="mjpeg", pix_fmt="yuv444p")},
        ExportError,
        "pixel format 'yuv444p' for codec 'mjpeg': expected yuvj420p",
    ),
    ("mjpeg limited", {"encoding": Encoding(codec="mjpeg", color_range="limited")}, ExportError, "always full range"),
    ("codec", {"encoding": Encoding(codec="vp9")}, ExportError, "codec 'vp9': expected one of mjpeg, ffv1, h264"),  # type: ignore[arg-type]
    (
        "h264 odd",
        {"left": shaped(3, (47, 64, 3)), "right": shaped(3, (47, 64, 3)), "encoding": Encoding(codec="h264")},
        ExportError,
        "64x47 for codec 'h264': expected an even width and height",
    ),
    ("two files", {"layout": "top-bottom", "two_files": True}, ExportError, "only layout 'separate' has two files"),
    (
        "row option",
        {"layout": "row-interleaved"},
        ExportError,
        r"pass Layout\(kind='row-interleaved', left_rows='even' or 'odd'\)",
    ),
    ("layout", {"layout": "checkerboard"}, ExportError, "layout 'checkerboard': expected one of separate"),
    ("fps text", {"fps": "fast"}, ExportError, "fps = 'fast': expected a Fraction, an int or 'num/den'"),
    ("fps range", {"fps": 0}, StimulusFormatError, "fps = 0: expected a positive frame rate"),
    ("id", {"stimulus_id": "../up"}, StimulusFormatError, "id = '../up': expected an id of"),
    (
        "aspect",
        {"display_aspect": "100"},
        StimulusFormatError,
        "display_aspect = 100: expected a width/height ratio from 1/10 to 10",
    ),
]


@pytest.mark.parametrize(("name", "changes", "error", "pattern"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals_leave_nothing_behind(
    tmp_path: Path, name: str, changes: dict[str, object], error: type[Exception], pattern: str
) -> None:
    kwargs: dict[str, object] = {"left": LEFT, "right": RIGHT, "fps": 25, "stimulus_id": "clip"} | changes
    with pytest.raises(error, match=pattern):
        write_stimulus(tmp_path / "out", **kwargs)  # type: ignore[arg-type]
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


def test_frame_planes_remove_line_padding() -> None:
    rng = np.random.default_rng(5)
    packed = rng.integers(0, 256, (72, 50), dtype=np.uint8)  # yuv420p 50x48 as PyAV packs it: Y, then U, V
    frame = av.VideoFrame.from_ndarray(packed, format="yuv420p")
    assert frame.planes[0].line_size > 50  # the decoder-style padding this test is about
    y, u, v = frame_planes(frame)
    assert y.shape == (48, 50) and u.shape == v.shape == (24, 25)
    assert np.array_equal(y, packed[:48])
    assert np.array_equal(np.concatenate([u.ravel(), v.ravel()]), packed[48:].ravel())
    rgb = rng.integers(0, 256, (5, 7, 3), dtype=np.uint8)
    (plane,) = frame_planes(av.VideoFrame.from_ndarray(rgb, format="rgb24"))
    assert np.array_equal(plane, rgb)
    with pytest.raises(ExportError, match="pixel format 'nv12' has no checksum definition"):
        frame_planes(av.VideoFrame(16, 16, "nv12"))


def test_untitled_two_stream_files_pick_streams_by_position(tmp_path: Path) -> None:
    path = tmp_path / "untitled.mkv"
    with av.open(str(path), "w", format="matroska") as container:
        streams = [container.add_stream("ffv1", rate=25) for _ in range(2)]  # all streams before any packet
        for stream in streams:
            stream.width, stream.height, stream.pix_fmt = 16, 16, "yuv444p"
        for stream, value in zip(streams, (10, 240), strict=True):
            frame = av.VideoFrame.from_ndarray(np.full((16, 16, 3), value, np.uint8), format="rgb24").reformat(
                format="yuv444p"
            )
            frame.pts = 0
            container.mux(stream.encode(frame))
            container.mux(stream.encode(None))
    with av.open(str(path)) as container:
        assert pick_video_stream(container, "left", path).index == 0
        assert pick_video_stream(container, "right", path).index == 1
    titled = tmp_path / "titled"
    write_stimulus(titled, "t", LEFT[:1], RIGHT[:1], fps=25)
    with av.open(str(titled / "t.mkv")) as container:
        with pytest.raises(
            ExportError, match="no video stream for 'frames': a stream is the 'left' or the 'right' eye's"
        ):
            pick_video_stream(container, "frames", titled / "t.mkv")


def test_digests_report_each_decoded_frame_and_name_a_file_ffmpeg_cannot_open(tmp_path: Path) -> None:
    written = write_stimulus(tmp_path, "p", LEFT, RIGHT, fps=25)
    ticks: list[int] = []
    digests = stimulus_digests(
        tmp_path, written.manifest.layout, written.manifest.media, on_frame=lambda: ticks.append(1)
    )
    assert len(ticks) == 6 and {role: len(d) for role, d in digests.items()} == {"left": 3, "right": 3}
    assert digests == {role: list(d) for role, d in (written.manifest.checksums.streams.items())}  # type: ignore[union-attr]
    (tmp_path / "junk.mkv").write_bytes(b"not a movie" * 50)
    with pytest.raises(ExportError, match=r"'.*junk\.mkv' cannot be opened as a video"):
        stimulus_digests(tmp_path, Layout(kind="side-by-side"), Media(file="junk.mkv"))
