"""The geometry keys of a rig's eyes (corners_px, mesh): what is refused, in one line naming the rig
file, the key and the rule, and what a good one becomes in the compositor's settings."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import tomli_w

from presenter.errors import RigError
from presenter.gpu.screen_regions import eye_regions
from presenter.gpu.settings import CompositorSettings
from presenter.rig import load_rig
from presenter.rig.geometry import MAX_MESH_NODES, region_size
from presenter.rig.values import OUTPUT_MODES

SQUARE = [[10.0, 5.0], [90.0, 0.0], [95.0, 100.0], [0.0, 90.0]]  # in a 100x100 region (side-by-side 200x100)


def _rig(tmp_path: Path, left: dict[str, Any], *, mode: str = "side-by-side", name: str = "lab.toml") -> Path:
    path = tmp_path / name
    data = {"schema_version": 1, "output": {"mode": mode}, "display": {"kind": "offscreen", "size_px": [200, 100]},
            "eyes": {"left": left}}  # fmt: skip
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def _refusal(path: Path) -> str:
    with pytest.raises(RigError) as info:
        load_rig(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"rig {str(path)!r} [eyes.left] "), message
    return message


def _mesh(tmp_path: Path, data: object, name: str = "left-mesh.json") -> str:
    (tmp_path / name).write_text(json.dumps(data), encoding="utf-8")
    return name


def _grid(rows: int, cols: int, size: float = 100.0) -> list[list[float]]:
    return [[size * i / (cols - 1), size * j / (rows - 1)] for j in range(rows) for i in range(cols)]


@pytest.mark.parametrize(
    ("corners", "rule"),
    [
        ([[0, 0], [100, 0], [0, 100], [100, 100]], "folds at the bottom-right, bottom-left corner"),  # crossed
        ([[0, 0], [100, 0], [30, 30], [0, 100]], "folds at the bottom-right corner"),  # not convex
        (
            [[0, 0], [0, 100], [100, 100], [100, 0]],
            "they go counter-clockwise (a mirror is mirror_h / mirror_v, not the corners' order)",
        ),  # reversed
        ([[0, 0], [0.5, 0], [0.5, 0.5], [0, 0.5]], "its area is 0.25 px^2"),  # degenerate
    ],
)
def test_corners_that_fold_the_image_are_refused(tmp_path: Path, corners: list[list[float]], rule: str) -> None:
    message = _refusal(_rig(tmp_path, {"corners_px": corners}))
    assert "[eyes.left] corners_px = " in message and "expected a convex quadrilateral, clockwise" in message
    assert message.endswith(rule), message


def test_corners_far_outside_the_region_or_of_the_wrong_shape_are_refused(tmp_path: Path) -> None:
    far = _refusal(_rig(tmp_path, {"corners_px": [[0, 0], [250, 0], [100, 100], [0, 100]]}))
    assert "x in [-100, 200], y in [-100, 200] for its 100x100 px), not [250, 0]" in far
    huge = _refusal(_rig(tmp_path, {"corners_px": [[0, 0], [1e6, 0], [100, 100], [0, 100]]}))
    assert "each within +-16384" in huge
    assert "expected four [x, y]" in _refusal(_rig(tmp_path, {"corners_px": [[0, 0], [100, 0], [100, 100]]}))


def test_combinations_the_geometry_refuses(tmp_path: Path) -> None:
    scaled = _refusal(_rig(tmp_path, {"corners_px": SQUARE, "scale": 1.5}))
    assert "corners_px = " in scaled and "no corners_px with offset_px or scale set" in scaled
    assert "no mesh where corners_px is set" in _refusal(_rig(tmp_path, {"corners_px": SQUARE, "mesh": "m.json"}))
    combined = _refusal(_rig(tmp_path, {"corners_px": SQUARE}, mode="anaglyph"))
    assert "no corners_px for [output] mode = 'anaglyph' (both eyes share the screen's pixels)" in combined


@pytest.mark.parametrize(
    ("data", "rule"),
    [
        ({"rows": 2, "cols": 2, "points_px": [[0, 0], [100, 0], None, [100, 100]]}, "points_px[2] (row 1, column 0) = None"),
        ({"rows": 2, "cols": 3, "points_px": _grid(2, 2)}, "points_px has 4 nodes: expected rows * cols = 6"),
        ({"rows": 2, "cols": 2, "points_px": [[0, 0], [100, 0], [100, 100], [0, 100]]}, "the cell at row 0, column 0"),
        ({"rows": 1, "cols": 300, "points_px": []}, f"rows * cols <= {MAX_MESH_NODES}"),
        ({"rows": 130, "cols": 130, "points_px": []}, f"rows * cols <= {MAX_MESH_NODES}"),
        ({"rows": 2, "cols": 2, "points_px": _grid(2, 2), "interpolation": "cubic"}, "expected one of bilinear, spline"),
        ({"rows": 2, "cols": 2, "points_px": _grid(2, 2), "colour": 1}, 'keys "rows", "cols"'),
        ([1, 2, 3], "expected an object"),
        ({"rows": 2, "cols": 2, "points_px": _grid(2, 2, size=400.0)}, "not [400, 0]"),
    ],
)  # fmt: skip
def test_mesh_files_with_holes_folds_or_too_many_nodes_are_refused(tmp_path: Path, data: object, rule: str) -> None:
    message = _refusal(_rig(tmp_path, {"mesh": _mesh(tmp_path, data)}))
    assert f"[eyes.left] mesh: mesh file '{tmp_path / 'left-mesh.json'}'" in message and rule in message, message


def test_unreadable_mesh_files_are_refused(tmp_path: Path) -> None:
    assert "No such file" in _refusal(_rig(tmp_path, {"mesh": "missing.json"}))
    (tmp_path / "nan.json").write_text('{"rows": 2, "cols": 2, "points_px": [[0, NaN], [1, 0], [1, 1], [0, 1]]}')
    assert "not finite" in _refusal(_rig(tmp_path, {"mesh": "nan.json"}))


def test_a_good_geometry_reaches_the_compositor_settings(tmp_path: Path) -> None:
    mesh = _mesh(tmp_path, {"rows": 3, "cols": 2, "interpolation": "spline", "points_px": _grid(3, 2)})
    path = _rig(tmp_path, {"mesh": mesh, "mirror_h": True})
    settings = CompositorSettings.from_rig(load_rig(path))
    assert settings.left.mesh is not None and settings.left.mesh.interpolation == "spline"
    assert settings.left.mesh.node(2, 1) == (100.0, 100.0) and settings.left.mirror_h
    settings = CompositorSettings.from_rig(load_rig(_rig(tmp_path, {"corners_px": SQUARE})))
    assert settings.left.corners_px == tuple(tuple(point) for point in SQUARE) and settings.right.corners_px is None


def test_the_presenter_does_not_start_on_a_folded_rig(tmp_path: Path) -> None:
    path = _rig(tmp_path, {"corners_px": [[0, 0], [100, 0], [0, 100], [100, 100]]})
    done = subprocess.run(
        [sys.executable, "-m", "presenter", "selftest", "--rig", str(path), "--seconds", "0.1"],
        capture_output=True, text=True, timeout=120, check=False,
    )  # fmt: skip
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stderr.strip().splitlines() == [
        f"presenter selftest: rig {str(path)!r} [eyes.left] corners_px = [[0, 0], [100, 0], [0, 100], [100, 100]]: "
        "expected a convex quadrilateral, clockwise on the buffer, of at least 1 px^2 (no fold of the image): "
        "it folds at the bottom-right, bottom-left corner"
    ]


@pytest.mark.parametrize("size", [(200, 100), (641, 241)])
def test_the_rigs_region_sizes_are_the_compositors(size: tuple[int, int]) -> None:
    """presenter.rig.geometry.region_size (which the rig checks use before any GL) lays the eyes out as
    presenter.gpu.screen_regions does (the right or bottom half of an odd size one pixel more)."""
    for mode in OUTPUT_MODES:
        for rig_layout, layout in (("two-windows", "two-buffers"), ("spanning", "spanning")):
            settings = CompositorSettings(mode=mode, size_px=size, dual_projector=layout)
            sizes = {region.rect.pixels()[2:] for region in eye_regions(settings)}
            expected = region_size(mode, rig_layout, size)
            assert sizes == {expected} or (len(sizes) == 2 and expected == max(sizes)), (mode, layout, sizes)
