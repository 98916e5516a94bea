"""Every refusal of a load, each a StimulusError naming the file and the problem; a refused load leaves
the stimuli already resident untouched."""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Callable
from pathlib import Path

import av
import numpy as np
import pytest

from presenter.errors import StimulusError
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media import open_stimulus, spec_from_manifest, spec_from_path
from presenter.media.spec import StimulusSpec
from presenter.output.offscreen import OffscreenOutput
from protocol.stimulus import Checksums, Media, read_manifest, write_manifest
from protocol.testpattern import decode_tag
from tests.presenter.media.conftest import Written


def _edited(written: Written, tmp_path: Path, name: str, **changes: object) -> Path:
    """A copy of manifest `name` in tmp_path with fields changed, its media referenced where it is."""
    manifest = read_manifest(written.manifest(name))
    media = {key: str(written.folder / value) for key, value in manifest.media.items()}
    if "media" in changes:
        media.update(changes.pop("media"))  # type: ignore[arg-type]
    path = tmp_path / f"{name}.stim.toml"
    write_manifest(path, dataclasses.replace(manifest, media=Media(**media), **changes))
    return path


def _single_stream_movie(path: Path, pix_fmt: str, codec: str = "ffv1", title: str | None = "left") -> Path:
    with av.open(str(path), "w") as container:
        stream = container.add_stream(codec, rate=25)
        stream.width, stream.height, stream.pix_fmt = 64, 48, pix_fmt
        if title:
            stream.metadata["title"] = title
        for _ in range(3):
            frame = av.VideoFrame.from_ndarray(np.zeros((48, 64, 3), np.uint8), format="rgb24").reformat(format=pix_fmt)
            container.mux(stream.encode(frame))
        container.mux(stream.encode(None))
    return path


def missing_file(written: Written, tmp_path: Path) -> tuple[StimulusSpec, str]:
    return spec_from_path(
        tmp_path / "nowhere.mkv", layout="separate"
    ), r"\(.*nowhere.mkv\): file not found: '.*nowhere.mkv'"


def missing_manifest_media(written: Written, tmp_path: Path) -> tuple[Path, str]:
    path = _edited(written, tmp_path, "separate", media={"file": str(tmp_path / "gone.mkv")})
    return path, r"\[media\] file = '.*gone.mkv': expected an existing media file"


def not_a_video(written: Written, tmp_path: Path) -> tuple[StimulusSpec, str]:
    path = tmp_path / "notes.mkv"
    path.write_text("these are not frames\n" * 50, encoding="utf-8")
    return spec_from_path(
        path, layout="separate"
    ), r"\(.*notes.mkv\): not a video: '.*notes.mkv' cannot be opened by FFmpeg"


def truncated(written: Written, tmp_path: Path) -> tuple[Path, str]:
    data = (written.folder / "separate.mkv").read_bytes()
    cut = tmp_path / "cut.mkv"
    cut.write_bytes(data[: len(data) * 6 // 10])
    path = _edited(written, tmp_path, "separate", media={"file": str(cut)}, checksums=None)
    return path, (
        r"\(.*cut.mkv\): truncated: the (left|right) stream of '.*cut.mkv' ends after [0-4] frames; "
        r"its container declares 5"
    )


def missing_eye_stream(written: Written, tmp_path: Path) -> tuple[StimulusSpec, str]:
    one = _single_stream_movie(tmp_path / "one.mkv", "yuv420p")
    return spec_from_path(one, layout="separate"), (
        r"missing eye stream: '.*one.mkv' has 1 video stream: a separate-eye file needs two \(titles: 'left'\); "
        r"if the file holds both eyes in one stream, pass --layout"
    )


def count_mismatch_manifest(written: Written, tmp_path: Path) -> tuple[Path, str]:
    path = _edited(written, tmp_path, "separate", frame_count=6, checksums=None)
    return path, r"\(.*separate.mkv\): frame count mismatch: decoded 5 stored frames, .*separate.stim.toml says 6"


def count_mismatch_eyes(written: Written, tmp_path: Path) -> tuple[Path, str]:
    short = {"right": str(written.folder / "short-right.mkv")}
    path = _edited(written, tmp_path, "two-files", media=short, checksums=None)
    return path, r"frame count mismatch between eyes: left 5, right 4 frames"


def checksum_mismatch(written: Written, tmp_path: Path) -> tuple[Path, str]:
    manifest = read_manifest(written.manifest("separate"))
    assert manifest.checksums is not None
    right = list(manifest.checksums.streams["right"])
    right[3] = "0123456789abcdef"
    streams = {**manifest.checksums.streams, "right": tuple(right)}
    checksums = Checksums(algorithm=manifest.checksums.algorithm, streams=streams)
    path = _edited(written, tmp_path, "separate", checksums=checksums)
    return path, r"checksum mismatch: stream 'right' frame 3: decoded [0-9a-f]{16}, the manifest lists 0123456789abcdef"


def size_mismatch_eyes(written: Written, tmp_path: Path) -> tuple[Path, str]:
    wide = {"right": str(written.folder / "wide-right.mkv")}
    path = _edited(written, tmp_path, "two-files", media=wide, checksums=None)
    return path, r"size mismatch between eyes: left 160x120, right 176x120"


def size_mismatch_manifest(written: Written, tmp_path: Path) -> tuple[Path, str]:
    path = _edited(written, tmp_path, "separate", eye_size=(320, 240), checksums=None)
    return path, r"size mismatch: the media holds 160x120 per eye, .*separate.stim.toml says 320x240"


def unsupported_pixel_format(written: Written, tmp_path: Path) -> tuple[StimulusSpec, str]:
    alpha = _single_stream_movie(tmp_path / "alpha.mkv", "yuva420p", title=None)
    return spec_from_path(alpha, layout="top-bottom"), (
        r"\(.*alpha.mkv\): unsupported pixel format 'yuva420p': expected one of yuv420p, yuvj420p"
    )


REFUSALS: dict[str, Callable[[Written, Path], tuple[StimulusSpec | Path, str]]] = {
    f.__name__: f  # type: ignore[misc]
    for f in (
        missing_file, missing_manifest_media, not_a_video, truncated, missing_eye_stream, count_mismatch_manifest,
        count_mismatch_eyes, checksum_mismatch, size_mismatch_eyes, size_mismatch_manifest, unsupported_pixel_format,
    )
}  # fmt: skip


@pytest.mark.gl
@pytest.mark.parametrize("case", list(REFUSALS))
def test_refusal_names_file_and_problem_and_leaves_resident_stimuli(
    gl_ctx: object, written: Written, tmp_path: Path, case: str
) -> None:
    settings = CompositorSettings(mode="mono-right", size_px=(160, 120))
    with OffscreenOutput(settings, ctx=gl_ctx, max_layers=2) as output:
        output.preload(open_stimulus(spec_from_manifest(written.manifest("top-bottom"))))
        resident = output.residency.resident_bytes
        target, pattern = REFUSALS[case](written, tmp_path)
        with pytest.raises(StimulusError, match=pattern) as refused:
            spec = target if isinstance(target, StimulusSpec) else spec_from_manifest(target)
            output.preload(open_stimulus(spec))
        assert "stimulus" in str(refused.value)
        assert output.residency.resident_bytes == resident
        assert [s.stimulus_id for s in output.residency] == ["top-bottom"]
        output.render(StereoPlan.of("top-bottom", 4))
        assert decode_tag(output.read("screen")).index == 4


def test_checksums_can_be_skipped_but_counts_cannot(written: Written, tmp_path: Path) -> None:
    path, _ = checksum_mismatch(written, tmp_path)
    decoder = open_stimulus(spec_from_manifest(path), verify_checksums=False)
    frames = []
    while (frame := decoder.take(block=True)) is not None:
        frames.append((frame.eye, frame.index))
    assert decoder.finished and len(frames) == 10
    path, pattern = count_mismatch_manifest(written, tmp_path)
    decoder = open_stimulus(spec_from_manifest(path), verify_checksums=False)
    with pytest.raises(StimulusError, match=pattern):
        while decoder.take(block=True) is not None:
            pass


def test_a_missing_manifest_is_named(tmp_path: Path) -> None:
    message = f"stimulus manifest '{tmp_path / 'x.stim.toml'}': file not found"
    with pytest.raises(StimulusError, match=re.escape(message)):
        spec_from_manifest(tmp_path / "x.stim.toml")


def test_a_bad_layout_option_is_named(tmp_path: Path) -> None:
    with pytest.raises(StimulusError, match="layout 'interlaced': expected one of separate, side-by-side"):
        spec_from_path(tmp_path / "a.mkv", layout="interlaced")  # type: ignore[arg-type]
