"""The presenter's GPU side: residency of whole stimuli, the compositor for every output mode, overlays.

    residency = Residency(ctx, budget_bytes=rig_budget, max_layers=None)
    stimulus = preload(residency, open_stimulus(spec))            # or PreloadTask(...).step(max_bytes)
    compositor = Compositor(ctx, CompositorSettings.from_rig(rig), residency)
    compositor.render(StereoPlan.of("grasp-01", k, OverlayState(...)), surfaces)

Surfaces are the physical buffers of the output mode (`settings.surface_names`): framebuffers named
'left'/'right' or 'screen'; `quad_buffer_surfaces` gives a real stereo window's GL_BACK_LEFT/RIGHT.
"""

from presenter.gpu.colour import ANAGLYPH_MODES, AnaglyphMode, anaglyph_matrices, yuv_to_rgb
from presenter.gpu.compositor import Compositor, Surface
from presenter.gpu.overlays import (
    CORNERS,
    Corner,
    FixationSpot,
    OverlayState,
    PhotodiodePatch,
    fixation_spot,
)
from presenter.gpu.preload import PreloadTask, preload
from presenter.gpu.quadbuffer import (
    GL_BACK_LEFT,
    GL_BACK_RIGHT,
    has_stereo_visual,
    quad_buffer_surfaces,
)
from presenter.gpu.residency import (
    EyeTextures,
    PendingStimulus,
    Residency,
    ResidentStimulus,
    eye_gpu_bytes,
    format_bytes,
    layers_per_chunk,
    stimulus_gpu_bytes,
)
from presenter.gpu.screen_regions import COMBINED_MODES, EyeRegion, Rect, eye_regions, image_rect
from presenter.gpu.settings import (
    OUTPUT_MODES,
    CompositorSettings,
    DualProjectorLayout,
    EyeTransform,
    OutputMode,
    RowParity,
    budget_bytes_from_rig,
)
from presenter.gpu.stereo_plan import LayerRef, StereoPlan, plan_from_frame_plan

__all__ = [
    "ANAGLYPH_MODES",
    "COMBINED_MODES",
    "CORNERS",
    "GL_BACK_LEFT",
    "GL_BACK_RIGHT",
    "OUTPUT_MODES",
    "AnaglyphMode",
    "Compositor",
    "CompositorSettings",
    "Corner",
    "DualProjectorLayout",
    "EyeRegion",
    "EyeTextures",
    "EyeTransform",
    "FixationSpot",
    "LayerRef",
    "OutputMode",
    "OverlayState",
    "PendingStimulus",
    "PhotodiodePatch",
    "PreloadTask",
    "Rect",
    "Residency",
    "ResidentStimulus",
    "RowParity",
    "StereoPlan",
    "Surface",
    "anaglyph_matrices",
    "budget_bytes_from_rig",
    "eye_gpu_bytes",
    "eye_regions",
    "fixation_spot",
    "format_bytes",
    "has_stereo_visual",
    "image_rect",
    "layers_per_chunk",
    "plan_from_frame_plan",
    "preload",
    "quad_buffer_surfaces",
    "stimulus_gpu_bytes",
    "yuv_to_rgb",
]
