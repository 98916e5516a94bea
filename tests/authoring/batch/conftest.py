"""The batch tests' base: a spec of four variants over the render example, shrunk to render fast."""

from __future__ import annotations

from pathlib import Path

import pytest

from authoring.cli import main

SPEC = """\
schema_version = 1
scene = "scene/SCENE.toml"
id = "grasp"
[[time]]
scale = 1.0
[[time]]
scale = 2.0
[[material]]
name = "scene"
[[material]]
name = "red"
base_rgb = [0.9, 0.1, 0.1]
shading = "unlit"
"""


@pytest.fixture
def batch(tmp_path: Path) -> Path:
    """A spec of four variants (two time scales x two materials) over a tiny example scene."""
    assert main(["render", "--example", str(tmp_path / "scene"), "--example-frames", "6"]) == 0
    scene = tmp_path / "scene" / "SCENE.toml"
    scene.write_text(scene.read_text(encoding="utf-8").replace("[768, 288]", "[192, 72]"), encoding="utf-8")
    spec = tmp_path / "variants.toml"
    spec.write_text(SPEC, encoding="utf-8")
    return spec
