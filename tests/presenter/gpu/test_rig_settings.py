"""Rig integration: compositor settings from the bundled rig files, and plans from the core's FramePlan."""

from __future__ import annotations

import pytest

from presenter.core import FixationState, FramePlan
from presenter.errors import RigError
from presenter.gpu.overlays import FixationSpot, OverlayState, PhotodiodePatch, fixation_spot
from presenter.gpu.settings import CompositorSettings, EyeTransform, budget_bytes_from_rig
from presenter.gpu.stereo_plan import LayerRef, StereoPlan, plan_from_frame_plan
from presenter.rig import load_rig, resolve_rig, with_overrides


def test_offscreen_rig() -> None:
    rig = load_rig(resolve_rig("offscreen"))
    settings = CompositorSettings.from_rig(rig)
    assert (settings.mode, settings.size_px) == ("side-by-side", (1536, 576))
    assert settings.photodiode == PhotodiodePatch(corner="bottom-left", size_px=40)
    assert budget_bytes_from_rig(rig) == 2048 * 10**6


def test_rear_projection_rig_keeps_mirrors_corner_and_swap() -> None:
    rig = load_rig(resolve_rig("polarized-dual-projector"))
    rig = with_overrides(rig, {"eyes.swap_eyes": True, "eyes.right.offset_px": (3.0, -2.0), "eyes.right.scale": 0.98})
    settings = CompositorSettings.from_rig(rig, size_px=(1024, 768))
    assert (settings.mode, settings.dual_projector) == ("dual-projector", "two-buffers")
    assert settings.surface_names == ("left", "right")
    assert settings.left == EyeTransform(mirror_h=True)
    assert settings.right == EyeTransform(mirror_h=True, offset_px=(3.0, -2.0), scale=0.98)
    assert settings.swap_eyes and settings.photodiode == PhotodiodePatch(corner="bottom-right", size_px=48)


def test_spanning_passive_and_preview_rigs() -> None:
    spanning = CompositorSettings.from_rig(load_rig(resolve_rig("spanning-dual-projector")), size_px=(2048, 768))
    assert (spanning.dual_projector, spanning.surface_names) == ("spanning", ("screen",))
    passive = CompositorSettings.from_rig(load_rig(resolve_rig("passive-3d-monitor")), size_px=(1920, 1080))
    assert (passive.mode, passive.left_row_parity) == ("row-interleaved", "even")
    assert passive.photodiode is not None and passive.photodiode.corner == "top-right"
    preview = CompositorSettings.from_rig(load_rig(resolve_rig("preview-window")))
    assert (preview.mode, preview.anaglyph, preview.tag_overlay) == ("anaglyph", "dubois", True)
    assert preview.background_rgb == (0.2, 0.2, 0.2)


def test_a_rig_without_a_size_needs_one() -> None:
    rig = load_rig(resolve_rig("quad-buffer"))
    message = r"rig '.*quad-buffer.toml' \[display\] size_px: not set and no window size given"
    with pytest.raises(RigError, match=message):
        CompositorSettings.from_rig(rig)


def test_frame_plans_become_stereo_plans() -> None:
    fixation = FixationState(visible=True, x=0.5, y=-0.25, radius=0.02, luminance=0.9, dim_luminance=0.1, dimmed=True)
    frame = FramePlan(vsync=10, t_target=1.0, content="frame", stimulus_id="grasp", left_frame=3, right_frame=3,
                      photodiode=True, fixation=fixation)  # fmt: skip
    assert plan_from_frame_plan(frame) == StereoPlan(
        left=LayerRef(stimulus_id="grasp", frame=3),
        right=LayerRef(stimulus_id="grasp", frame=3),
        overlays=OverlayState(
            fixation=FixationSpot(x=0.5, y=-0.25, radius=0.02, luminance=0.9, dim_luminance=0.1),
            fixation_dimmed=True,
            photodiode_white=True,
        ),
    )
    blank = FramePlan(vsync=11, t_target=1.1, content="blank", fixation=FixationState())
    assert plan_from_frame_plan(blank) == StereoPlan()


def test_the_rigs_fixation_spot() -> None:
    assert fixation_spot(load_rig(resolve_rig("offscreen")).overlays.fixation) is None  # visible = false
    spot = fixation_spot(load_rig(resolve_rig("spanning-dual-projector")).overlays.fixation)
    assert spot == FixationSpot(x=0.0, y=0.0, radius=0.01, luminance=1.0, dim_luminance=0.3)
