"""The rig copy: keys set in the rig's own text (comments kept), read back equal, the source untouched."""

from __future__ import annotations

import tomllib
from pathlib import Path

from presenter.calibration.rig_copy import write_rig_copy

RIG = """# my lab's rig
schema_version = 1

[output]
mode = "dual-projector"   # two projectors

[eyes.left]
mirror_h = true           # rear projection
crosstalk = [
    0.5,
    0.5,
]

[eyes.left.colour]
gamma = 2.0
target_gamma = 2.2        # the stimuli's

[overlays]
tag = false
"""


def test_keys_are_set_in_place_and_the_comments_stay(tmp_path: Path) -> None:
    source = tmp_path / "lab.toml"
    source.write_text(RIG)
    output = tmp_path / "lab-calibrated.toml"
    kept = write_rig_copy(
        source, output,
        {"eyes.left": {"crosstalk": [0.02, 0.03, 0.01]}, "eyes.left.colour": {"response": "left.csv"},
         "eyes.right": {"corners_px": [[0.5, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]]},
         "eyes.right.colour": {"gamma": [2.1, 2.2, 2.3]}},
        remove={"eyes.left.colour": ("gamma",)},
    )  # fmt: skip
    assert kept and source.read_text() == RIG
    text = output.read_text()
    data = tomllib.loads(text)
    assert data["eyes"]["left"] == {"mirror_h": True, "crosstalk": [0.02, 0.03, 0.01],
                                    "colour": {"target_gamma": 2.2, "response": "left.csv"}}  # fmt: skip
    assert data["eyes"]["right"] == {"corners_px": [[0.5, 0.0], [10.0, 0.0], [10.0, 5.0], [0.0, 5.0]],
                                     "colour": {"gamma": [2.1, 2.2, 2.3]}}  # fmt: skip
    assert data["overlays"] == {"tag": False} and data["output"] == {"mode": "dual-projector"}
    for comment in ("# my lab's rig", "# two projectors", "# rear projection", "# the stimuli's"):
        assert comment in text
    assert text.index("[eyes.left.colour]") < text.index("[overlays]")  # the copy keeps the rig's order


def test_a_rig_written_with_dotted_keys_is_written_afresh_and_says_so(tmp_path: Path) -> None:
    source = tmp_path / "dotted.toml"
    source.write_text('schema_version = 1\noutput.mode = "quad-buffer"\neyes.left.mirror_h = true\n')
    output = tmp_path / "copy.toml"
    kept = write_rig_copy(source, output, {"eyes.left": {"crosstalk": 0.04}})
    data = tomllib.loads(output.read_text())
    assert not kept and output.read_text().startswith("# dotted.toml with calibration keys (written afresh")
    assert data == {"schema_version": 1, "output": {"mode": "quad-buffer"},
                    "eyes": {"left": {"mirror_h": True, "crosstalk": 0.04}}}  # fmt: skip
