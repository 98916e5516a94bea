"""The built-in skinned hand on llvmpipe: exported to glTF and read back it renders the same picture,
and `authoring model show --preview` draws its five-view contact sheet."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from authoring.cli import main
from authoring.errors import ModelError
from authoring.geometry.camera import Camera
from authoring.model.library import load_model, save_model
from authoring.model.poses import pose_dofs
from authoring.render.contact import BACKGROUND_RGB, VIEWS
from authoring.render.job import prepare
from authoring.render.pipeline import render_frames
from authoring.render.scene import load_scene
from protocol.util.json_files import write_json
from tests.authoring.render.scenes import actor_scene, write_cameras

pytestmark = pytest.mark.gl


def _scene(folder: Path, model: str, skinning: str) -> Path:
    return actor_scene(folder, f"{Path(model).stem}-{skinning}", model=model, pose="grip.pose.json", eye_size=(384, 144),
                       skinning=skinning, background="[0.1, 0.1, 0.12]")  # fmt: skip


@pytest.mark.parametrize("skinning", ["linear", "dual-quaternion"])
def test_the_hand_exported_as_a_skinned_gltf_renders_the_same(gl_ctx: Any, tmp_path: Path, skinning: str) -> None:
    model = load_model("hand-right")
    glb, _ = save_model(model, tmp_path / "hand.glb")
    cams = [Camera.looking_at((0.25 + dx, 0.35, 0.0), (0.0, 0.09, 0.02), image_size=(384, 144), fov_deg=30.0, up=(0, 0, 1))
            for dx in (-0.03, 0.03)]  # fmt: skip
    write_cameras(tmp_path, cams[0], cams[1])
    q = 0.5 * (pose_dofs(model, "rest") + pose_dofs(model, "fist"))  # half-way to the fist: every joint bent
    write_json(
        tmp_path / "grip.pose.json",
        {"dofs": dict(zip(model.dofs.names, q.tolist(), strict=True))},
        "pose",
        error=ModelError,
    )
    built_in = next(render_frames(prepare(load_scene(_scene(tmp_path, "hand-right", skinning))), 0, 1))
    read_back = next(render_frames(prepare(load_scene(_scene(tmp_path, glb.name, skinning))), 0, 1))
    for a, b in zip(built_in, read_back, strict=True):
        drawn = np.abs(a.astype(int) - np.array([89, 89, 97])).max(axis=2) > 10  # not the background
        assert drawn.sum() > 3000
        assert np.abs(a.astype(int) - b.astype(int)).max() <= 2


def test_model_show_preview_writes_a_contact_sheet_of_five_views(gl_ctx: Any, tmp_path: Path,
                                                                 capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    out = tmp_path / "hand.png"
    assert main(["model", "show", "hand-right", "--preview", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["views"] == [v[0] for v in VIEWS] == ["front", "side", "back", "palm", "fist"]
    sheet = cv2.cvtColor(cv2.imread(str(out)), cv2.COLOR_BGR2RGB).astype(int)
    assert sheet.shape == (320, 5 * 320, 3)
    corner = sheet[-1, -1]  # the background
    assert np.abs(corner / 255.0 - np.array(BACKGROUND_RGB)).max() < 0.02
    panels = [sheet[:, k * 320 : (k + 1) * 320] for k in range(5)]
    areas = []
    for panel in panels:
        hand = np.abs(panel - corner).max(axis=2) > 20
        areas.append(int(hand.sum()))
        skin = panel[hand]
        assert np.median(skin[:, 0]) > np.median(skin[:, 2])  # skin: warmer than it is blue
    assert min(areas) > 4000
    assert areas[4] < 0.8 * areas[3]  # the fist covers less than the open palm
    assert len({tuple(p[::8, ::8].ravel()[:2000]) for p in panels}) == 5  # five different pictures
