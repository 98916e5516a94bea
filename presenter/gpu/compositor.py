"""The compositor: one `StereoPlan` into the physical buffers of the settings' output mode.

A `Surface` is one physical buffer: a framebuffer, plus for a real quad-buffer window a `select`
callable that picks GL_BACK_LEFT or GL_BACK_RIGHT of the default framebuffer after binding it
(`presenter.gpu.quadbuffer`). The quad-buffer emulation, dual-projector "two-buffers", frame-sequential
output (its output shows them on alternate refreshes) and every offscreen output are two ordinary
framebuffers named 'left' and 'right'; single-buffer modes draw one surface named 'screen'.

Per refresh, each surface is cleared to the background and drawn by one shader pass
(presenter/gpu/shaders/buffer.frag.glsl) that samples the displayed eyes' resident planes directly:
every pixel gets its eye's picture (YUV to RGB, letterboxed, scaled, offset and mirrored, with its
tag: `presenter.gpu.eye_slots`), and in the combined modes (row-, column-interleaved, checkerboard,
anaglyph) both eyes' pictures at that pixel, fixation spots included, interleaved or mixed, with no
intermediate image. An eye with a geometry (corners or a mesh: `presenter.gpu.warp`) is warped in
that same pass, over the pixels its warped image covers, its tag with it. The pass covers only the rectangles where a picture is not background: each
eye's image in its region in turn in the modes that split the buffer between the eyes (side-by-side,
top-bottom, spanning dual-projector; one eye per buffer or mono), whose fixation spots are drawn
after it, and both eyes' pictures at once in the combined modes. Last, the photodiode patch goes
into a corner of every surface, and in frame-sequential output the sync mark (white in 'left',
black in 'right') for the shutter glasses' emitter.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from presenter.errors import OutputError
from presenter.gpu.calibration import pass_calibration
from presenter.gpu.colour import anaglyph_matrices, glsl_mat3, yuv_to_rgb
from presenter.gpu.eye_slots import EMPTY, EyeSlot, SlotWarp, eye_slot, intersection, union
from presenter.gpu.overlay_painter import OverlayPainter
from presenter.gpu.programs import PASS_UNITS, Programs
from presenter.gpu.residency import Residency
from presenter.gpu.screen_regions import COMBINED_MODES, eye_regions, photodiode_rect, sync_rect
from presenter.gpu.settings import CompositorSettings
from presenter.gpu.stereo_plan import StereoPlan
from presenter.gpu.warp import MeshMap, mesh_map
from presenter.media.frames import ColorMatrix, ColorRange

__all__ = ["Compositor", "Surface"]

log = logging.getLogger(__name__)

_IDENTITY: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
_NO_OFFSET: tuple[float, ...] = (0.0, 0.0, 0.0)
_EYE_CODES = {"left": 0, "right": 1}
# per slot: its planes' and its tag's texture units, and the define for YUV planes (made once, not per refresh)
_PLANE_UNITS = tuple(tuple(PASS_UNITS[f"slot{slot}_plane{plane}"] for plane in range(3)) for slot in range(2))
_TAG_UNITS = (PASS_UNITS["slot0_tag"], PASS_UNITS["slot1_tag"])
_YUV_DEFINES = ("SLOT0_YUV", "SLOT1_YUV")
_CORNERS_DEFINES = ("SLOT0_CORNERS", "SLOT1_CORNERS")
_MESH_DEFINES = ("SLOT0_MESH", "SLOT1_MESH")
_MESH_UNITS = (PASS_UNITS["slot0_mesh"], PASS_UNITS["slot1_mesh"])
_NO_TAG_SHARE = (0.0, 0.0)
# the buffer pass' layout per combined mode (presenter/gpu/shaders/buffer.frag.glsl); others: SPLIT
_LAYOUTS = {"row-interleaved": "ROWS", "column-interleaved": "COLUMNS", "checkerboard": "CHECKERBOARD",
            "anaglyph": "ANAGLYPH"}  # fmt: skip


@functools.lru_cache(maxsize=8)
def _yuv_uniforms(
    matrix: ColorMatrix, color_range: ColorRange, bits: int = 8
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    m, offset = yuv_to_rgb(matrix, color_range, bits)
    # a 16-bit texture of `bits`-bit codes samples as code / 65535; the matrix wants code / (2^bits - 1)
    scale = 1.0 if bits == 8 else 65535.0 / ((1 << bits) - 1)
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


class Compositor:
    """Draws plans for one `CompositorSettings` from the stimuli resident in `residency`."""

    def __init__(self, ctx: Any, settings: CompositorSettings, residency: Residency) -> None:
        self.ctx = ctx
        self.residency = residency
        self.programs = Programs(ctx)
        self.overlays = OverlayPainter(ctx, self.programs)
        self._samplers = [ctx.sampler(repeat_x=False, repeat_y=False) for _ in range(6)]
        self._mesh_textures: dict[int, tuple[MeshMap, Any]] = {}  # id -> (the map, held: its id stays its, texture)
        self._responses: Any = None  # the calibration's response texture, where an eye has one
        self._settings = settings
        self.settings = settings

    @property
    def settings(self) -> CompositorSettings:
        return self._settings

    @settings.setter
    def settings(self, settings: CompositorSettings) -> None:
        """New settings (rig change, a key in the preview window)."""
        self._settings = settings
        self._release_meshes()
        for region in eye_regions(settings):  # a mesh's map is made now (seconds), not at the first image
            transform = settings.transform(region.display_eye)
            if transform.mesh is not None:
                _, _, width, height = region.rect.pixels()
                self._mesh_texture(mesh_map(transform.mesh, (width, height), (transform.mirror_h, transform.mirror_v)))
        gl_filter = self.ctx.LINEAR if settings.texture_filter == "linear" else self.ctx.NEAREST
        for sampler in self._samplers:
            sampler.filter = (gl_filter, gl_filter)
        left, right = anaglyph_matrices(settings.anaglyph, gains=settings.anaglyph_gains)
        parity = {"row-interleaved": settings.left_row_parity, "column-interleaved": settings.left_column_parity,
                  "checkerboard": settings.left_cell_parity}.get(settings.mode, "even")  # fmt: skip
        self._layout = _LAYOUTS.get(settings.mode, "SPLIT")
        self._set_calibration(settings)
        self._pass_uniforms: dict[str, Any] = {
            **self._calibration.uniforms,
            "background": settings.background_rgb,
            "buffer_height": settings.size_px[1],
            "left_parity": 0 if parity == "even" else 1,
            "left_matrix": glsl_mat3(left),
            "right_matrix": glsl_mat3(right),
        }
        # the background as each displayed eye is shown it (calibrated: both eyes' background there)
        background = settings.background_rgb
        shown = self._calibration.shown
        self._eye_backgrounds = {"left": shown(0, background, background), "right": shown(1, background, background)}
        left_bg, right_bg = (np.asarray(self._eye_backgrounds[eye]) for eye in ("left", "right"))
        differ = bool(np.any(np.round(left_bg * 65535.0) != np.round(right_bg * 65535.0)))
        # where the eyes' backgrounds differ, the split layouts clear each region to its own, and the
        # interleaved layouts draw them interleaved (the pass' BACKGROUNDS variant) before the pass
        self._region_clears = differ and self._layout == "SPLIT"
        self._interleaved_background = differ and self._layout in ("ROWS", "COLUMNS", "CHECKERBOARD")
        # outside both eyes' pictures an anaglyph shows the background through both matrices
        self._clear_rgb = (
            tuple(float(c) for c in np.clip(left @ left_bg + right @ right_bg, 0.0, 1.0))
            if settings.mode == "anaglyph"
            else self._eye_backgrounds[eye_regions(settings)[0].display_eye]
        )

    def _set_calibration(self, settings: CompositorSettings) -> None:
        calibration = pass_calibration(settings.mode, settings.left_calibration, settings.right_calibration)
        self._calibration = calibration
        # the split layouts' crosstalk needs the other eye's picture: slot 1, sampled
        self._other_eye = "CROSSTALK" in calibration.defines and self._layout == "SPLIT"
        self._calibration_defines = calibration.defines + (("OTHER_EYE",) if self._other_eye else ())
        if self._responses is not None:
            self._responses.release()
            self._responses = None
        texels = calibration.response_texels
        if texels is not None:
            self._responses = self.ctx.texture((texels.shape[1], texels.shape[0]), 4, texels.tobytes(), dtype="f4")

    def render(self, plan: StereoPlan, surfaces: Mapping[str, Surface]) -> None:
        """Draw `plan` into every surface of the settings' mode (`surfaces` keyed by name)."""
        settings = self._settings
        missing = [name for name in settings.surface_names if name not in surfaces]
        if missing:
            raise OutputError(
                f"output mode {settings.mode}: needs surfaces {', '.join(settings.surface_names)}; "
                f"missing {', '.join(missing)}"
            )
        slots = [
            (region.surface, eye_slot(settings, region, plan, self._display_aspect)) for region in eye_regions(settings)
        ]
        height = settings.size_px[1]
        self.ctx.scissor = None
        for name in settings.surface_names:
            surface = surfaces[name]
            surface.use()
            self.ctx.clear(*self._clear_rgb, 1.0)
            if settings.mode in COMBINED_MODES:  # both regions are the whole buffer
                left, right = (slot for _, slot in slots)
                if self._interleaved_background:
                    backgrounds = [self._eye_backgrounds["left"], self._eye_backgrounds["right"]]
                    self.programs.draw_pass(
                        (self._layout, "BACKGROUNDS"), left.region, **self._pass_uniforms, backgrounds=backgrounds
                    )
                if left.warp is None and right.warp is None:
                    self._draw_pass(union(left.content, right.content), left, right)
                    self._draw_pass(union(left.tag, right.tag), left, right, tag=True)
                else:  # a warped tag lies anywhere in its image (rigs refuse this; the preview's m may show it)
                    self._draw_pass(union(left.content, right.content), left, right, tag=True)
            else:
                for index, (surface_name, own) in enumerate(slots):
                    if surface_name == name:  # the other displayed eye (itself in mono) is slot 1
                        self._draw_split(own, slots[(index + 1) % len(slots)][1])
            if settings.photodiode is not None:
                patch = photodiode_rect(settings.size_px, settings.photodiode)
                self.overlays.patch(patch, white=plan.overlays.photodiode_white, surface_height=height)
            if settings.sync is not None:  # frame-sequential: which eye this buffer's refresh is for
                mark = sync_rect(settings.size_px, settings.sync)
                self.overlays.patch(mark, white=name == "left", surface_height=height)

    def _draw_split(self, own: EyeSlot, other: EyeSlot) -> None:
        """One eye's region of a split layout: its image (warped: the pixels it covers), its tag, then
        its spot, a flat disc; with the crosstalk (OTHER_EYE) wherever either eye's picture is not
        background, its spot included (`content` bounds a warped picture too)."""
        if self._region_clears:
            self.ctx.clear(*self._eye_backgrounds[own.display_eye], 1.0, viewport=own.region)
        drawn = intersection(own.image if own.warp is None else own.warp.drawn, own.region)
        if self._other_eye:
            x, y = other.region[0] - own.region[0], other.region[1] - own.region[1]
            there = other.content  # at the same place of this eye's view
            drawn = intersection(union(own.content, (there[0] - x, there[1] - y, there[2], there[3])), own.region)
        if own.warp is not None:  # the tag is warped with the image: one draw
            self._draw_pass(drawn, own, other, tag=True)
        else:
            self._draw_pass(drawn, own, other)
            self._draw_pass(intersection(own.tag, own.region), own, other, tag=True)
        if own.fixation != EMPTY and not self._other_eye:
            level = (own.fixation_level,) * 3
            self.ctx.scissor = own.region
            self.overlays.fixation(own.fixation, self._calibration.shown(_EYE_CODES[own.display_eye], level, level))
            self.ctx.scissor = None

    def _display_aspect(self, stimulus_id: str) -> float:
        return self.residency.get(stimulus_id).description.display_aspect

    def _draw_pass(self, rect: tuple[int, int, int, int], *slots: EyeSlot, tag: bool = False) -> None:
        """Draw `rect` of the bound buffer with the pass: slot 0 and slot 1 as the layout takes them;
        with `tag`, the pass that also samples the eyes' tags, drawn again over the tag boxes only (so
        that the rest of the picture pays no tag test: the same pixels, as the pass computes them)."""
        if rect[2] <= 0 or rect[3] <= 0:
            return
        defines = [self._layout, *self._calibration_defines]
        if self._responses is not None:
            self._responses.use(PASS_UNITS["response"])
        uniforms: dict[str, list[Any]] = {name: [] for name in (
            "region_px", "image_px", "mirror", "layer", "yuv_to_rgb", "yuv_offset", "tag_px", "fixation_px",
            "fixation_level", "display_eye", "warp", "tag_share")}  # fmt: skip
        for index, slot in enumerate(slots):
            matrix, offset, layer = _IDENTITY, _NO_OFFSET, 0.0
            # SPLIT samples slot 1 only for the crosstalk (OTHER_EYE)
            if slot.layer is not None and (index == 0 or self._layout != "SPLIT" or self._other_eye):
                stimulus = self.residency.get(slot.layer.stimulus_id)
                textures, layer_index = stimulus.locate(slot.stimulus_eye, slot.layer.frame)
                pixels = stimulus.description.pixels
                for unit, texture in zip(_PLANE_UNITS[index], textures, strict=False):
                    texture.use(unit)
                    self._samplers[unit].use(unit)
                layer = float(layer_index)
                if pixels.kind == "yuv":
                    defines.append(_YUV_DEFINES[index])
                    matrix, offset = _yuv_uniforms(pixels.matrix, pixels.range, pixels.bits)
                if slot.warp is not None:
                    self._use_warp(index, slot.warp, defines)
                if tag and slot.tag[2] > 0:
                    tag_texture = self.overlays.tag_texture(
                        slot.display_eye, slot.layer.frame, slot.tag[2], slot.tag[3]
                    )
                    self.overlays.bind_tag(tag_texture, _TAG_UNITS[index], warped=slot.warp is not None)
                    if "TAG" not in defines:
                        defines.append("TAG")
            for name, value in (("region_px", slot.region), ("image_px", slot.image),
                                ("mirror", (float(slot.mirror[0]), float(slot.mirror[1]))), ("layer", layer),
                                ("yuv_to_rgb", matrix), ("yuv_offset", offset), ("tag_px", slot.tag),
                                ("fixation_px", slot.fixation), ("fixation_level", slot.fixation_level),
                                ("display_eye", _EYE_CODES[slot.display_eye]),
                                ("warp", slot.warp.matrix if slot.warp and slot.warp.matrix else _IDENTITY),
                                ("tag_share", slot.warp.tag_share if slot.warp else _NO_TAG_SHARE)):  # fmt: skip
                uniforms[name].append(value)
        self.programs.draw_pass(tuple(defines), rect, **self._pass_uniforms, **uniforms)

    def _use_warp(self, index: int, warp: SlotWarp, defines: list[str]) -> None:
        """Select slot `index`'s geometry in the pass: its define, and a mesh's map on its unit."""
        if warp.mesh_map is None:
            defines.append(_CORNERS_DEFINES[index])
            return
        defines.append(_MESH_DEFINES[index])
        self._mesh_texture(warp.mesh_map).use(_MESH_UNITS[index])

    def _mesh_texture(self, warp_map: MeshMap) -> Any:
        """The RG32F texture of a mesh's map, made once per map and settings."""
        held = self._mesh_textures.get(id(warp_map))
        if held is None:
            uv = np.ascontiguousarray(warp_map.uv[::-1])  # GL rows from the bottom
            texture = self.ctx.texture((uv.shape[1], uv.shape[0]), 2, data=uv.tobytes(), dtype="f4")
            texture.filter = (self.ctx.NEAREST, self.ctx.NEAREST)
            held = self._mesh_textures[id(warp_map)] = (warp_map, texture)
        return held[1]

    def _release_meshes(self) -> None:
        for _, texture in self._mesh_textures.values():
            texture.release()
        self._mesh_textures.clear()

    def release(self) -> None:
        self._release_meshes()
        if self._responses is not None:
            self._responses.release()
        self.overlays.release()
        for sampler in self._samplers:
            sampler.release()
        self.programs.release()
