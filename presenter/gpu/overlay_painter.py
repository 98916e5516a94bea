"""Drawing the overlays that go over a finished buffer: photodiode patch, sync mark, a split mode's
fixation spot; and the tag textures the buffer pass samples (the descriptions: `presenter.gpu.overlays`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from presenter.errors import PresenterError
from presenter.gpu.programs import Programs
from presenter.gpu.screen_regions import Rect
from presenter.media.frames import Eye
from protocol.testpattern import MIN_HEIGHT_PX, MIN_WIDTH_PX, make_frame

__all__ = ["OverlayPainter"]


class OverlayPainter:
    """Draws the overlays drawn after the buffer pass (photodiode patch, sync mark, a split mode's
    fixation spot) into the current framebuffer, and keeps the tag textures the pass samples."""

    def __init__(self, ctx: Any, programs: Programs) -> None:
        self.ctx = ctx
        self.programs = programs
        self._tag_textures: dict[tuple[Eye, int, int], Any] = {}
        self._tag_sampler = ctx.sampler(repeat_x=False, repeat_y=False)
        self._tag_sampler.filter = (ctx.NEAREST, ctx.NEAREST)
        self._warped_tag_sampler = ctx.sampler(repeat_x=False, repeat_y=False)  # bilinear, as the image it is part of

    def patch(self, drawn: Rect, *, white: bool, surface_height: int) -> None:
        level = 1.0 if white else 0.0
        self.programs.draw("solid", drawn.gl(surface_height), colour=(level, level, level), disc=0)

    def fixation(self, drawn: tuple[int, int, int, int], colour: tuple[float, float, float]) -> None:
        """The spot inscribed in `drawn` (its bounding square, GL coordinates) in `colour` (the spot's
        grey level as the display calibration shows it)."""
        self.programs.draw("solid", drawn, colour=colour, disc=1)

    def tag_texture(self, eye: Eye, frame: int, width: int, height: int) -> Any:
        """A 1-layer RGB texture array holding the test-pattern tag of (`eye`, `frame`) at `width` x
        `height` (at least the test pattern's smallest frame), one kept per eye and size."""
        if width < MIN_WIDTH_PX or height < MIN_HEIGHT_PX:
            raise PresenterError(
                f"tag overlay {width}x{height} px: expected at least {MIN_WIDTH_PX}x{MIN_HEIGHT_PX} (a test-pattern frame)"
            )
        image = np.ascontiguousarray(make_frame(eye=eye, index=frame, width=width, height=height), dtype=np.uint8)
        texture = self._tag_textures.get((eye, width, height))
        if texture is None:
            texture = self.ctx.texture_array((width, height, 1), 3, dtype="f1")
            self._tag_textures[(eye, width, height)] = texture
        texture.write(image, viewport=(0, 0, 0, width, height, 1))
        return texture

    def bind_tag(self, texture: Any, unit: int, *, warped: bool = False) -> None:
        """Bind a tag texture to `unit` with nearest sampling (one tag texel per buffer pixel), or,
        `warped` with an eye's geometry, bilinear sampling, as the image is."""
        texture.use(unit)
        (self._warped_tag_sampler if warped else self._tag_sampler).use(unit)

    def release(self) -> None:
        for texture in self._tag_textures.values():
            texture.release()
        self._tag_textures.clear()
        self._tag_sampler.release()
        self._warped_tag_sampler.release()
