"""Tagged test stimuli written once per session with authoring's writer, in every layout and codec."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from authoring.export import Encoding, write_stimulus
from protocol.stimulus import Layout
from protocol.testpattern import make_stereo_frames

FRAMES = 5
SIZE = (160, 120)

# name -> (layout, writer options)
LAYOUTS: dict[str, tuple[Layout | str, dict[str, object]]] = {
    "separate": ("separate", {}),
    "two-files": ("separate", {"two_files": True}),
    "side-by-side": ("side-by-side", {}),
    "top-bottom": ("top-bottom", {}),
    "row-interleaved": (Layout(kind="row-interleaved", left_rows="odd"), {}),
    "frame-sequential": (Layout(kind="frame-sequential", first_eye="right"), {}),
    "image-folders": ("image-folders", {}),
}


@dataclass(frozen=True)
class Written:
    folder: Path
    frames: int

    def manifest(self, name: str) -> Path:
        return self.folder / f"{name}.stim.toml"


@pytest.fixture(scope="session")
def written(tmp_path_factory: pytest.TempPathFactory) -> Written:
    folder = tmp_path_factory.mktemp("stimuli")
    left, right = make_stereo_frames(FRAMES, *SIZE)
    for name, (layout, options) in LAYOUTS.items():
        write_stimulus(
            folder,
            name,
            list(left),
            list(right),
            fps=25,
            layout=layout,
            **options,  # type: ignore[arg-type]
        )
    write_stimulus(folder, "swapped", list(left), list(right), fps=25, layout="side-by-side", swap_eyes=True)
    write_stimulus(folder, "x264", list(left), list(right), fps=25, encoding=Encoding(codec="h264"))
    write_stimulus(folder, "ffv1-444-rows", list(left), list(right), fps=25,
                   layout=Layout(kind="row-interleaved", left_rows="even"),
                   encoding=Encoding(codec="ffv1", pix_fmt="yuv444p"))  # fmt: skip
    short_l, short_r = make_stereo_frames(FRAMES - 1, *SIZE)
    write_stimulus(folder, "short", list(short_l), list(short_r), fps=25, two_files=True)
    wide_l, wide_r = make_stereo_frames(FRAMES, 176, 120)
    write_stimulus(folder, "wide", list(wide_l), list(wide_r), fps=25, two_files=True)
    odd_l, odd_r = make_stereo_frames(FRAMES, 100, 76)  # line padding in every plane
    write_stimulus(folder, "padded", list(odd_l), list(odd_r), fps=25)
    write_stimulus(
        folder, "foreign", list(left), list(right), fps=25, layout="top-bottom", manifest=False, catalog=folder
    )
    return Written(folder=folder, frames=FRAMES)
