"""How the eye views show the stereo pair: each eye in its own view, or both as a red-cyan anaglyph.

`compose(view, pair)` gives the two pictures the eye views show. With "anaglyph" both views show the
same picture: the red channel of the left eye's, the green and blue of the right eye's (colour
red-cyan, as Psychtoolbox's anaglyph mode and Bino's red/cyan colour output do), so that with
red-cyan glasses a person sees the recording, and the model drawn over it, in depth.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

__all__ = ["STEREO_VIEWS", "StereoView", "anaglyph", "compose"]

StereoView = Literal["eyes", "anaglyph"]
STEREO_VIEWS: tuple[StereoView, ...] = ("eyes", "anaglyph")
Image = NDArray[np.uint8]


def anaglyph(left: Image, right: Image) -> Image:
    """Red from `left`, green and blue from `right` (RGB images of one size)."""
    if left.shape != right.shape or left.ndim != 3 or left.shape[2] != 3:
        raise ValueError(f"anaglyph: expected two RGB images of one size, got {left.shape} and {right.shape}")
    out = right.copy()
    out[..., 0] = left[..., 0]
    return out


def compose(view: StereoView, pair: tuple[Image, Image]) -> tuple[Image, Image]:
    """The pictures of the left and right eye views for `view`."""
    if view == "eyes":
        return pair
    both = anaglyph(*pair)
    return both, both
