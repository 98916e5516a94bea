"""Text over a window: OpenCV draws it into a small RGBA image, moderngl blends it over the framebuffer.

    overlay = TextOverlay(window)                        # an OpenWindow: drawn in its context
    ctx.screen.use()                                     # after the compositor's surfaces are in it
    overlay.draw(boxes, target_size_px=window_size)      # presenter.output.status_line.TextBox
    overlay.release()

Each box's text becomes an RGBA image (`text_image`: white text on a translucent black box,
`presenter.output.status_line`'s metrics), uploaded to a texture only when that text is new (the
textures of the last few texts are kept), and drawn as one blended quad. It draws into whatever
framebuffer is bound: the preview's window, or the mirror window's composition, never the compositor's
surfaces (what `serve --verify-tags` reads back). cv2's Hershey font has ASCII only: other characters
are drawn as `?`.
"""

from __future__ import annotations

import collections
from collections.abc import Sequence
from typing import Any

import cv2
import moderngl
import numpy as np

from presenter.output.open_window import OpenWindow
from presenter.output.status_line import LINE_PX, PAD_PX, TextBox, box_height

__all__ = ["TextOverlay", "text_image"]

_FONT = cv2.FONT_HERSHEY_SIMPLEX
_SCALE = 0.45
_THICKNESS = 1
_BASELINE_PX = 13  # from the top of a line to the text's baseline
_BOX_ALPHA = 170  # of the box behind the text (0..255)
_KEPT = 16  # textures of the last texts drawn, kept for reuse


def _ascii(text: str) -> str:
    return "".join(c if 32 <= ord(c) < 127 else "?" for c in text)


def text_image(lines: Sequence[str], *, min_width: int = 0) -> np.ndarray:
    """`lines` as an (H, W, 4) uint8 RGBA image, row 0 at the top: white text on a translucent black
    box `box_height(len(lines))` high and at least `min_width` wide."""
    shown = [_ascii(line) for line in lines]
    widths = [cv2.getTextSize(line, _FONT, _SCALE, _THICKNESS)[0][0] for line in shown]
    width = max([min_width, *(w + 2 * PAD_PX for w in widths), 1])
    image = np.zeros((box_height(len(shown)), width, 4), dtype=np.uint8)
    image[..., 3] = _BOX_ALPHA
    for index, line in enumerate(shown):
        origin = (PAD_PX, PAD_PX + index * LINE_PX + _BASELINE_PX)
        cv2.putText(image, line, origin, _FONT, _SCALE, (255, 255, 255, 255), _THICKNESS, cv2.LINE_AA)
    return image


class TextOverlay:
    """Draws `TextBox`es into the bound framebuffer of `window`'s context (see the module docstring)."""

    def __init__(self, window: OpenWindow) -> None:
        self.window = window
        self.ctx = window.ctx
        self._textures: collections.OrderedDict[tuple[tuple[str, ...], int], Any] = collections.OrderedDict()
        self.uploads = 0  # texts turned into textures so far (each new text costs one)

    def _texture(self, box: TextBox) -> Any:
        key = (box.lines, box.width)
        texture = self._textures.get(key)
        if texture is not None:
            self._textures.move_to_end(key)
            return texture
        image = text_image(box.lines, min_width=box.width)
        texture = self.ctx.texture((image.shape[1], image.shape[0]), 4, np.ascontiguousarray(image[::-1]).tobytes())
        self.uploads += 1
        self._textures[key] = texture
        while len(self._textures) > _KEPT:
            self._textures.popitem(last=False)[1].release()
        return texture

    def draw(self, boxes: Sequence[TextBox], *, target_size_px: tuple[int, int]) -> list[tuple[int, int, int, int]]:
        """Blend `boxes` over the bound framebuffer, `target_size_px` its size (for the y flip); returns
        where each box went, (x, y, width, height) from the top-left."""
        drawn: list[tuple[int, int, int, int]] = []
        if not boxes:
            return drawn
        ctx = self.ctx
        ctx.scissor = None
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        try:
            for box in boxes:
                texture = self._texture(box)
                width, height = texture.size
                where = (box.x, box.y, int(width), int(height))
                self.window.copy(texture, where, target_height=target_size_px[1])
                drawn.append(where)
        finally:
            ctx.disable(moderngl.BLEND)
        return drawn

    def release(self) -> None:
        for texture in self._textures.values():
            texture.release()
        self._textures.clear()
