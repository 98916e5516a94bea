"""Every Matroska file the writer makes carries its eyes' shape: FFmpeg reads the stream's sample
aspect back, and the file's own bytes (DisplayWidth x DisplayHeight, read by a separate EBML reader)
say one eye's shape, whatever the layout and codec."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import av
import pytest

from authoring.export import Encoding, write_stimulus
from authoring.export.errors import ExportError
from authoring.export.matroska_display import set_display_aspect
from protocol.stimulus import LAYOUTS as ALL_LAYOUTS
from protocol.stimulus import Layout
from tests.authoring.ebml import video_tracks
from tests.authoring.test_stimfile_helpers import eye_frames

EYE_W, EYE_H = 96, 36  # a PAL-like field: shown at 4:3, each pixel half as wide as tall
LAYOUTS = [  # every layout stored as video
    Layout(kind=kind, left_rows="even" if kind == "row-interleaved" else None,
           first_eye="left" if kind == "frame-sequential" else None)
    for kind in ALL_LAYOUTS if kind != "image-folders"
]  # fmt: skip


def _write(folder: Path, layout: Layout, codec: str, aspect: Fraction, size: tuple[int, int] = (EYE_W, EYE_H)) -> Path:
    frames = eye_frames(2, *size, seed=4)
    written = write_stimulus(folder, "clip", frames, frames, fps=50, layout=layout, encoding=Encoding(codec=codec),
                             display_aspect=aspect, manifest=False)  # type: ignore[arg-type]  # fmt: skip
    return folder / str(written.manifest.media.file)


@pytest.mark.parametrize("codec", ["mjpeg", "ffv1", "h264"])
@pytest.mark.parametrize("layout", LAYOUTS, ids=[layout.kind for layout in LAYOUTS])
def test_the_file_says_each_eyes_shape(tmp_path: Path, layout: Layout, codec: str) -> None:
    path = _write(tmp_path, layout, codec, Fraction(4, 3))
    with av.open(str(path)) as container:
        streams = list(container.streams.video)
        stored = (streams[0].width, streams[0].height)
        sars = [stream.sample_aspect_ratio for stream in streams]
        assert [len(list(container.decode(stream))) for stream in streams[:1]] == [
            4 if layout.kind == "frame-sequential" else 2
        ]
    # a field-multiplexed frame is shown whole at 4:3; in every other layout one eye's pixels make 4:3
    shown = Fraction(*stored) if layout.kind == "row-interleaved" else Fraction(EYE_W, EYE_H)
    assert sars == [Fraction(4, 3) / shown] * len(streams)
    for track in video_tracks(path):
        display = Fraction(track["DisplayWidth"], track["DisplayHeight"])
        if layout.kind == "row-interleaved":  # FFmpeg's rule: the display height is one field's rows
            assert track["DisplayHeight"] == stored[1] // 2 and display / 2 == Fraction(4, 3)
        else:
            assert display == Fraction(4, 3), track
        assert track.get("DisplayUnit", 0) in (0, 3)


def test_an_aspect_with_no_whole_pixel_width_is_written_as_a_ratio(tmp_path: Path) -> None:
    path = _write(tmp_path, Layout(kind="side-by-side"), "mjpeg", Fraction(16, 9), size=(50, 37))
    (track,) = video_tracks(path)
    assert (track["DisplayWidth"], track["DisplayHeight"], track["DisplayUnit"]) == (16, 9, 3)
    with av.open(str(path)) as container:
        assert container.streams.video[0].sample_aspect_ratio == Fraction(16, 9) / Fraction(50, 37)


def test_a_file_without_room_is_refused_naming_it(tmp_path: Path) -> None:
    path = tmp_path / "not.mkv"
    path.write_bytes(b"\x1a\x45\xdf\xa3\x80")
    with pytest.raises(ExportError, match="not.mkv"):
        set_display_aspect(path, [Fraction(1, 2)])
