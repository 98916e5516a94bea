"""*Stop render* and closing the window during a render, in one scripted session under Xvfb.

On a project made with the commands (`scripted.cli_project`, the synthetic 6-frame take): an export
to the catalog stopped once it has drawn 2 pairs (`after_pairs` holds the render there, so the stop
lands at that pair on any machine), a preview stopped before its one pair, and an export that the
window's close button stops after 1 pair. The status lines say what was drawn of what and that it
was stopped; the catalog is byte for byte the take's (no movie, manifest, entry or temporary): had
the close waited for the render's end instead of stopping it, the export would be in it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import pytest

from tests.authoring.workbench.scripted import cli_project, launch, layout
from tests.authoring.workbench.synthetic import FRAMES, cameras, feature_xyz

pytestmark = pytest.mark.window

POSE = {"root": {"position": [0.0, 0.0, 0.0], "quaternion": [1.0, 0.0, 0.0, 0.0]}, "dofs": {}}
TIP = [float(c) for c in cameras()[0].project(feature_xyz(0))[0]]


def _contents(folder: Path) -> dict[str, str]:
    """Every file under `folder` (hidden ones too) by its path, with its content's hash."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}  # fmt: skip


@pytest.fixture(scope="module")
def stopped(take: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    folder = tmp_path_factory.mktemp("render-stop")
    cli_project(folder, take, [{"feature": "tip", "frame": 0, "eye": "left", "uv": TIP}], POSE)
    steps: list[dict[str, Any]] = [
        {"frames": 2},
        {"click": "Export to catalog"},
        {"click": "Stop render", "after_pairs": 2}, {"screenshot": "export-stopped.png"},
        {"click": "Render preview"}, {"click": "Stop render", "after_pairs": 0}, {"screenshot": "preview-stopped.png"},
        {"click": "Export to catalog"}, {"close": True, "after_pairs": 1},
    ]  # fmt: skip
    return folder, launch(folder, steps, [], "grasp.project.json", log_info=True)


def test_stop_render_stops_an_export_where_the_step_lands_and_writes_nothing(
    stopped: tuple[Path, str], take: Path
) -> None:
    folder, _ = stopped
    assert layout(folder, "export-stopped")["status"] == (
        f"export stopped: 2 of {FRAMES} pairs drawn; nothing written to stimuli"
    )
    assert _contents(folder / "stimuli") == _contents(take / "stimuli")


def test_a_stopped_preview_shows_nothing_new(stopped: tuple[Path, str]) -> None:
    folder, _ = stopped
    assert layout(folder, "preview-stopped")["status"] == "preview stopped: 0 of 1 pairs drawn; nothing shown"


def test_closing_the_window_stops_the_render_it_is_running(stopped: tuple[Path, str], take: Path) -> None:
    folder, stderr = stopped
    assert "closing: the export stops before its next pair; nothing of it is kept" in stderr, stderr
    assert "exported" not in stderr, stderr
    assert _contents(folder / "stimuli") == _contents(take / "stimuli")  # the last export left nothing either
