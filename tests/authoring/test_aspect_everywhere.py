"""A bare movie `authoring testpattern` wrote, without its manifest, is shown at the shape its manifest
said (4:3 per eye for 768x288 fields, `testpattern --aspect`'s default), in every layout: the file
itself carries it, and `catalog add`, `catalog list` and `presenter inspect` print the same label."""

from __future__ import annotations

import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import pytest

from authoring.cli import main
from protocol.stimulus import read_manifest

LABEL = "display aspect 4:3 (1.333)"


@pytest.mark.parametrize("layout", ["side-by-side", "top-bottom", "separate", "row-interleaved"])
def test_a_bare_testpattern_movie_is_shown_at_its_manifests_aspect_by_every_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], layout: str
) -> None:
    made = tmp_path / "made"
    assert main(["testpattern", "--catalog", str(made), "--id", "tp", "--layout", layout, "--frames", "3"]) == 0
    said = read_manifest(made / "tp.stim.toml").display_aspect
    assert said == Fraction(4, 3)  # what the file must carry
    bare = tmp_path / "lab-movie.mkv"
    (made / "tp.mkv").rename(bare)
    catalog = tmp_path / "stimuli"
    options = ["--left-rows", "even"] if layout == "row-interleaved" else []
    assert main(["catalog", "add", str(bare), "--catalog", str(catalog), *options]) == 0
    added = capsys.readouterr().out
    assert f"768x288 per eye, {LABEL}" in added
    assert main(["catalog", "list", str(catalog)]) == 0
    listed = capsys.readouterr().out.splitlines()[1]
    assert "768x288   4:3 (1.333)" in listed
    inspect = subprocess.run(
        [sys.executable, "-m", "presenter", "inspect", str(bare), *options],
        capture_output=True, text=True, check=False, timeout=60,
    )  # fmt: skip
    assert inspect.returncode == 0, inspect.stderr
    assert f"eye size    768x288, {LABEL}" in inspect.stdout
