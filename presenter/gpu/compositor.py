"""The compositor: one `StereoPlan` into the physical buffers of the settings' output mode.

A `Surface` is one physical buffer: a framebuffer, plus for a real quad-buffer window a `select`
callable that picks GL_BACK_LEFT or GL_BACK_RIGHT of the default framebuffer after binding it
(`presenter.gpu.quadbuffer`). The quad-buffer emulation, dual-projector "two-buffers", frame-sequential
output (its output shows them on alternate refreshes) and every offscreen output are two ordinary
framebuffers named 'left' and 'right'; single-buffer modes draw one surface named 'screen'.

Per refresh: each surface is filled with the background; each displayed eye is drawn into its region
(scissored to it) as its letterboxed, scaled, offset and mirrored image, then its fixation spot and
optional tag; row-interleaved and anaglyph draw both eyes whole into intermediate images and combine
them per pixel; last, the photodiode patch goes into a corner of every surface, and in frame-sequential
output the sync mark (white in 'left', black in 'right') for the shutter glasses' emitter.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from presenter.errors import OutputError
from presenter.gpu.colour import anaglyph_matrices, glsl_mat3, yuv_to_rgb
from presenter.gpu.overlays import OverlayPainter
from presenter.gpu.programs import Programs, unbind_framebuffer
from presenter.gpu.residency import Residency
from presenter.gpu.screen_regions import (
    COMBINED_MODES,
    EyeRegion,
    Rect,
    eye_regions,
    fixation_rect,
    image_rect,
    mirror_rect,
    photodiode_rect,
    sync_rect,
    tag_rect,
)
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.media.frames import ColorMatrix, ColorRange, Eye, PlaneFormat

__all__ = ["Compositor", "Surface"]

log = logging.getLogger(__name__)

_OTHER_EYE: dict[Eye, Eye] = {"left": "right", "right": "left"}


@functools.lru_cache(maxsize=8)
def _yuv_uniforms(
    matrix: ColorMatrix, color_range: ColorRange, bits: int = 8
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    m, offset = yuv_to_rgb(matrix, color_range)
    # a 16-bit texture of `bits`-bit codes samples as code / 65535; the matrix wants 8-bit units
    # (code / 255 for 8 bits, code / (255 * 2^(bits - 8)) for deeper ones: the same levels, finer)
    scale = 1.0 if bits == 8 else 65535.0 / (255.0 * (1 << (bits - 8)))
    return glsl_mat3(m * scale), tuple(float(v) for v in offset)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Surface:
    """One physical buffer: `framebuffer`, and `select` run after binding it (e.g. glDrawBuffer)."""

    name: str
    framebuffer: Any
    select: Callable[[], None] | None = None

    def use(self) -> None:
        self.framebuffer.use()
        if self.select is not None:
            self.select()


# the combine shader's mode codes (presenter/gpu/shaders/combine.frag.glsl)
_COMBINE_CODES = {"row-interleaved": 0, "anaglyph": 1, "column-interleaved": 2, "checkerboard": 3}


class Compositor:
    """Draws plans for one `CompositorSettings` from the stimuli resident in `residency`."""

    def __init__(self, ctx: Any, settings: CompositorSettings, residency: Residency) -> None:
        self.ctx = ctx
        self.residency = residency
        self.programs = Programs(ctx)
        self.overlays = OverlayPainter(ctx, self.programs)
        self._samplers = [ctx.sampler(repeat_x=False, repeat_y=False) for _ in range(3)]
        self._intermediate: dict[Eye, tuple[Any, Any]] = {}
        self._settings = settings
        self.settings = settings

    @property
    def settings(self) -> CompositorSettings:
        return self._settings

    @settings.setter
    def settings(self, settings: CompositorSettings) -> None:
        """New settings (rig change, a key in the preview window); buffers are resized lazily."""
        if settings.size_px != self._settings.size_px:
            self._release_intermediate()
        self._settings = settings
        gl_filter = self.ctx.LINEAR if settings.texture_filter == "linear" else self.ctx.NEAREST
        for sampler in self._samplers:
            sampler.filter = (gl_filter, gl_filter)
        left, right = anaglyph_matrices(settings.anaglyph, gains=settings.anaglyph_gains)
        parity = {"row-interleaved": settings.left_row_parity, "column-interleaved": settings.left_column_parity,
                  "checkerboard": settings.left_cell_parity}.get(settings.mode, "even")  # fmt: skip
        self._combine_uniforms: dict[str, Any] = {
            "mode": _COMBINE_CODES.get(settings.mode, 1),
            "left_parity": 0 if parity == "even" else 1,
            "surface_height": settings.size_px[1],
            "left_matrix": glsl_mat3(left),
            "right_matrix": glsl_mat3(right),
        }

    def render(self, plan: StereoPlan, surfaces: Mapping[str, Surface]) -> None:
        """Draw `plan` into every surface of the settings' mode (`surfaces` keyed by name)."""
        settings = self._settings
        missing = [name for name in settings.surface_names if name not in surfaces]
        if missing:
            raise OutputError(
                f"output mode {settings.mode}: needs surfaces {', '.join(settings.surface_names)}; "
                f"missing {', '.join(missing)}"
            )
        regions = eye_regions(settings)
        height = settings.size_px[1]
        if settings.mode in COMBINED_MODES:
            for region in regions:
                _, framebuffer = self._intermediate_target(region.display_eye)
                framebuffer.use()
                self._fill_background()
                self._draw_eye(region, plan)
        for name in settings.surface_names:
            surface = surfaces[name]
            surface.use()
            if settings.mode in COMBINED_MODES:
                self._intermediate_target("left")[0].use(0)
                self._intermediate_target("right")[0].use(1)
                self.programs.draw("combine", (0, 0, *settings.size_px), **self._combine_uniforms)
            else:
                self._fill_background()
                for region in regions:
                    if region.surface == name:
                        self._draw_eye(region, plan)
            if settings.photodiode is not None:
                patch = photodiode_rect(settings.size_px, settings.photodiode)
                self.overlays.patch(patch, white=plan.overlays.photodiode_white, surface_height=height)
            if settings.sync is not None:  # frame-sequential: which eye this buffer's refresh is for
                mark = sync_rect(settings.size_px, settings.sync)
                self.overlays.patch(mark, white=name == "left", surface_height=height)

    def _fill_background(self) -> None:
        self.ctx.scissor = None
        self.programs.draw("solid", (0, 0, *self._settings.size_px), colour=self._settings.background_rgb, disc=0)

    def _draw_eye(self, region: EyeRegion, plan: StereoPlan) -> None:
        settings = self._settings
        height = settings.size_px[1]
        transform = settings.transform(region.display_eye)
        mirror = (transform.mirror_h, transform.mirror_v)
        stimulus_eye = _OTHER_EYE[region.display_eye] if settings.swap_eyes else region.display_eye
        layer = plan.left if stimulus_eye == "left" else plan.right
        self.ctx.scissor = region.rect.gl(height)
        try:
            if layer is not None:
                stimulus = self.residency.get(layer.stimulus_id)
                textures, index = stimulus.locate(stimulus_eye, layer.frame)
                image = image_rect(region.rect, stimulus.description.display_aspect, transform)
                drawn_image = mirror_rect(image, region.rect, transform)
                self._draw_layer(stimulus.description.pixels, textures, index, drawn_image, mirror)
                if settings.tag_overlay:
                    box = mirror_rect(tag_rect(image), region.rect, transform)
                    self.overlays.tag(
                        box, eye=region.display_eye, frame=layer.frame, mirror=mirror, surface_height=height
                    )
            spot = plan.overlays.fixation
            if spot is not None:
                drawn: Rect = mirror_rect(fixation_rect(region.rect, spot, transform), region.rect, transform)
                self.overlays.fixation(drawn, spot, dimmed=plan.overlays.fixation_dimmed, surface_height=height)
        finally:
            self.ctx.scissor = None

    def _draw_layer(
        self, pixels: PlaneFormat, textures: tuple[Any, ...], index: int, drawn: Rect, mirror: tuple[bool, bool]
    ) -> None:
        for unit, texture in enumerate(textures):
            texture.use(unit)
            self._samplers[unit].use(unit)
        viewport = drawn.gl(self._settings.size_px[1])
        if pixels.kind == "yuv":
            matrix, offset = _yuv_uniforms(pixels.matrix, pixels.range, pixels.bits)
            self.programs.draw(
                "eye_yuv", viewport, mirror=mirror, layer=float(index), yuv_to_rgb=matrix, yuv_offset=offset
            )
        else:
            self.programs.draw("eye_rgb", viewport, mirror=mirror, layer=float(index))
        for unit in range(len(textures)):
            self._samplers[unit].clear(unit)

    def _intermediate_target(self, eye: Eye) -> tuple[Any, Any]:
        if eye not in self._intermediate:
            texture = self.ctx.texture(self._settings.size_px, 4)
            self._intermediate[eye] = (texture, self.ctx.framebuffer(color_attachments=[texture]))
        return self._intermediate[eye]

    def _release_intermediate(self) -> None:
        if self._intermediate:
            unbind_framebuffer(self.ctx)
        for texture, framebuffer in self._intermediate.values():
            framebuffer.release()
            texture.release()
        self._intermediate.clear()

    def release(self) -> None:
        self._release_intermediate()
        self.overlays.release()
        for sampler in self._samplers:
            sampler.release()
        self.programs.release()
