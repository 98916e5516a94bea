"""The corner keys' logic without a window: which corner c selects, how far w a s d / W A S D move it,
moves that would fold the image refused, and what the settings then draw; and writing the corners
into a rig file (`presenter.rig.corners_file`), keeping the rest of it."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
import tomli_w

from presenter.errors import RigError
from presenter.gpu.settings import CompositorSettings, EyeTransform
from presenter.output.corner_nudge import CornerNudge
from presenter.rig import load_rig
from presenter.rig.corners_file import with_corners, write_corners
from presenter.rig.geometry import Mesh

SETTINGS = CompositorSettings(mode="side-by-side", size_px=(640, 240), right=EyeTransform(scale=0.5, offset_px=(4, 2)))


def test_c_steps_through_both_eyes_corners_then_none() -> None:
    nudge = CornerNudge(display_aspect=4 / 3)
    said = [nudge.next_corner(SETTINGS) for _ in range(9)]
    assert said[0] == "left eye top-left corner at [0, 0]" and said[2] == "left eye bottom-right corner at [320, 240]"
    # the right eye scaled 0.5 about its view's centre, then 4 px right and 2 px up
    assert (
        said[4] == "right eye top-left corner at [84, 58]" and said[6] == "right eye bottom-right corner at [244, 178]"
    )
    assert said[8] == "no corner selected" and nudge.next_corner(SETTINGS) == said[0]


def test_moves_are_1_or_10_px_and_replace_offset_and_scale() -> None:
    nudge = CornerNudge(display_aspect=4 / 3)
    assert nudge.move(SETTINGS, "d") == "no corner selected (c selects one)"
    for _ in range(5):
        nudge.next_corner(SETTINGS)  # the right eye's top-left
    for key in ("d", "D", "s", "W", "a"):
        said = nudge.move(SETTINGS, key)
    assert said == "right eye top-left corner at [94, 49]"
    drawn = nudge.applied(SETTINGS)
    assert drawn.right == EyeTransform(corners_px=((94.0, 49.0), (244.0, 58.0), (244.0, 178.0), (84.0, 178.0)))
    assert drawn.left == SETTINGS.left and nudge.corners.keys() == {"right"}


def test_a_move_that_would_fold_the_image_or_leave_the_region_is_refused() -> None:
    settings = CompositorSettings(mode="quad-buffer", size_px=(100, 100))
    nudge = CornerNudge(display_aspect=1.0)
    nudge.next_corner(settings)  # the left eye's top-left, at [0, 0]
    said = [nudge.move(settings, "D") for _ in range(10)]
    assert said[8] == "left eye top-left corner at [90, 0]"  # the tenth would put it on the top-right corner
    assert said[9] == "not moved: it folds at the top-left, top-right corner; left eye top-left corner at [90, 0]"
    for _ in range(19):
        nudge.move(settings, "A")
    assert nudge.corners["left"][0] == (-100.0, 0.0)  # as far outside as the region is wide
    assert nudge.move(settings, "a").startswith("not moved: points within the eye region's own size outside it")


def test_meshes_and_the_combined_modes_are_not_nudged() -> None:
    mesh = Mesh(source="m.json", rows=2, cols=2, interpolation="bilinear",
                points_px=((0.0, 0.0), (320.0, 0.0), (0.0, 240.0), (320.0, 240.0)))  # fmt: skip
    nudge = CornerNudge(display_aspect=4 / 3)
    with_mesh = CompositorSettings(mode="side-by-side", size_px=(640, 240), left=EyeTransform(mesh=mesh))
    assert nudge.next_corner(with_mesh) == "right eye top-left corner at [0, 0]"
    assert nudge.next_corner(CompositorSettings(mode="anaglyph")).startswith("no corners to move in mode anaglyph")


RIG = """schema_version = 1   # a comment
[output]
mode = "quad-buffer"
[display]
kind = "offscreen"
size_px = [320, 240]
[eyes.left]
mirror_h = true  # kept
corners_px = [
    [
        1.0,
        2.0,
    ],
    [319.0, 0.0], [320.0, 240.0], [0.0, 240.0]]
scale = 1.0
[overlays]
tag = true
"""
LEFT = ((3.0, 2.0), (319.0, 0.5), (320.0, 240.0), (0.0, 240.0))
RIGHT = ((1.0, 1.0), (300.0, 1.0), (300.0, 200.0), (1.0, 200.0))


def test_corners_are_written_into_the_rig_keeping_everything_else(tmp_path: Path) -> None:
    path = tmp_path / "lab.toml"
    path.write_text(RIG, encoding="utf-8")
    write_corners(path, {"left": LEFT, "right": RIGHT})
    text = path.read_text(encoding="utf-8")
    assert text.startswith("schema_version = 1   # a comment\n") and "mirror_h = true  # kept" in text
    assert "scale" not in text and text.count("corners_px") == 2 and text.endswith("[eyes.right]\n" +
        "corners_px = [[1.0, 1.0], [300.0, 1.0], [300.0, 200.0], [1.0, 200.0]]\n")  # fmt: skip
    rig = load_rig(path)
    assert (rig.eyes.left.corners_px, rig.eyes.right.corners_px, rig.overlays.tag) == (LEFT, RIGHT, True)


def test_a_rig_that_says_its_eyes_otherwise_is_refused_unchanged(tmp_path: Path) -> None:
    path = tmp_path / "dotted.toml"
    data = {"schema_version": 1, "output": {"mode": "quad-buffer"},
            "display": {"kind": "offscreen", "size_px": [320, 240]}, "eyes": {"left": {"mirror_v": True}}}  # fmt: skip
    text = tomli_w.dumps(data).replace("[eyes.left]\nmirror_v = true", "[eyes]\nleft.mirror_v = true")
    assert tomllib.loads(text)["eyes"]["left"] == {"mirror_v": True}
    path.write_text(text, encoding="utf-8")
    with pytest.raises(RigError, match=r"the edited file would not be a rig .*; the file is unchanged"):
        write_corners(path, {"left": LEFT})
    assert path.read_text(encoding="utf-8") == text
    assert with_corners("x = 1", {"right": RIGHT}).endswith(
        "[eyes.right]\ncorners_px = [[1.0, 1.0], [300.0, 1.0], [300.0, 200.0], [1.0, 200.0]]\n"
    )


def test_corners_placed_in_other_regions_than_the_rigs_are_refused_unchanged(tmp_path: Path) -> None:
    path = tmp_path / "lab.toml"
    path.write_text(RIG, encoding="utf-8")
    with pytest.raises(RigError, match=r"placed in eye regions of 160x240 px, but the rig's \[output\] mode = "
                       r"'quad-buffer' at \[display\] size_px = \[320, 240\] has 320x240"):  # fmt: skip
        write_corners(path, {"left": LEFT}, moved_in=(160, 240))  # e.g. a preview switched to side-by-side
    assert path.read_text(encoding="utf-8") == RIG
    write_corners(path, {"left": LEFT}, moved_in=(320, 240))
    assert load_rig(path).eyes.left.corners_px == LEFT
