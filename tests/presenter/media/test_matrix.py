"""Every input layout x every output mode: files written by authoring, decoded and preloaded by the
presenter, rendered offscreen; each displayed eye's region is read back and its tag decoded."""

from __future__ import annotations

import pytest

from presenter.gpu.settings import OUTPUT_MODES, CompositorSettings, EyeTransform
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media import open_stimulus, spec_from_manifest, spec_from_path
from presenter.media.spec import StimulusSpec
from presenter.output.offscreen import OffscreenOutput
from tests.presenter.gpu.eyes import decoded_tags, expected_tags
from tests.presenter.media.conftest import LAYOUTS, Written

MAX_LAYERS = 2  # 5 frames: array boundaries between frames 1|2 and 3|4


def _check_all_frames(gl_ctx: object, spec: StimulusSpec, settings: CompositorSettings, frames: int) -> None:
    with OffscreenOutput(settings, ctx=gl_ctx, max_layers=MAX_LAYERS) as output:
        stimulus = output.preload(open_stimulus(spec))
        assert stimulus.description.frame_count == frames
        assert len(stimulus.eyes["left"].chunks) == 3
        for frame in range(frames):
            output.render(StereoPlan.of(spec.stimulus_id, frame))
            assert decoded_tags(settings, output.read_all()) == expected_tags(settings, frame), (settings.mode, frame)


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_layout_by_mode(gl_ctx: object, written: Written, layout: str, mode: str) -> None:
    settings = CompositorSettings(mode=mode, size_px=(320, 240))
    _check_all_frames(gl_ctx, spec_from_manifest(written.manifest(layout)), settings, written.frames)


@pytest.mark.gl
@pytest.mark.parametrize("mode", OUTPUT_MODES)
def test_manifest_swap_and_rig_swap_and_mirrors(gl_ctx: object, written: Written, mode: str) -> None:
    # the file stores the eyes swapped and says so: the presenter undoes it, then the rig swaps again
    settings = CompositorSettings(
        mode=mode,
        size_px=(320, 240),
        swap_eyes=True,
        left=EyeTransform(mirror_v=True),
        right=EyeTransform(mirror_h=True),
    )
    _check_all_frames(gl_ctx, spec_from_manifest(written.manifest("swapped")), settings, written.frames)


@pytest.mark.gl
@pytest.mark.parametrize("name", ["x264", "ffv1-444-rows", "padded"])
def test_codecs_and_padded_planes(gl_ctx: object, written: Written, name: str) -> None:
    settings = CompositorSettings(mode="side-by-side", size_px=(320, 120))
    _check_all_frames(gl_ctx, spec_from_manifest(written.manifest(name)), settings, written.frames)


@pytest.mark.gl
def test_foreign_movie_from_the_catalog_and_from_a_layout_option(gl_ctx: object, written: Written) -> None:
    settings = CompositorSettings(mode="top-bottom", size_px=(320, 240))
    from_catalog = spec_from_path("foreign", catalog=written.folder)
    assert from_catalog.checksums is None and from_catalog.layout.kind == "top-bottom"
    _check_all_frames(gl_ctx, from_catalog, settings, written.frames)
    from_option = spec_from_path(written.folder / "foreign.mkv", layout="top-bottom")
    assert from_option.frame_count is None  # counted from the file's packets
    _check_all_frames(gl_ctx, from_option, settings, written.frames)
    two_files = spec_from_path(written.folder / "two-files-left.mkv", right=written.folder / "two-files-right.mkv")
    _check_all_frames(gl_ctx, two_files, settings, written.frames)
