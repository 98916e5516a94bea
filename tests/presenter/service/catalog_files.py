"""Tagged test-pattern stimuli in a catalog folder, written with authoring's writer (tests only)."""

from __future__ import annotations

from pathlib import Path

from authoring.export import write_stimulus
from protocol.testpattern import make_stereo_frames

EYE_SIZE = (160, 120)

# id -> (frames, fps)
STIMULI: dict[str, tuple[int, int]] = {"tp30": (10, 30), "tp60": (6, 60), "tp25": (4, 25)}

SMALL_RIG = """\
schema_version = 1
description = "small offscreen rig for the service tests"
[output]
mode = "side-by-side"
[display]
kind = "offscreen"
refresh_hz = 60.0
size_px = [640, 240]
[overlays.photodiode]
enabled = true
[clock]
kind = "virtual"
"""


def write_catalog(folder: Path, *, broken: bool = True) -> Path:
    """The STIMULI (and, with `broken`, a stimulus whose media is cut in half) in `folder`'s catalog."""
    for stimulus_id, (frames, fps) in STIMULI.items():
        left, right = make_stereo_frames(frames, *EYE_SIZE)
        write_stimulus(folder, stimulus_id, list(left), list(right), fps=fps, catalog=folder)
    if broken:
        left, right = make_stereo_frames(6, *EYE_SIZE)
        written = write_stimulus(folder, "broken", list(left), list(right), fps=30, catalog=folder)
        media = written.media["file"]
        data = media.read_bytes()
        media.write_bytes(data[: len(data) // 2])
    return folder


def write_rig(folder: Path, extra: str = "") -> Path:
    path = folder / "small.toml"
    path.write_text(SMALL_RIG + extra, encoding="utf-8")
    return path
