"""The sRGB transfer curve (IEC 61966-2-1): sRGB-encoded values in [0, 1] to linear light and back.

The project's colours (a scene's base_rgb, `MeshData.color_rgba` and its vertex colours, textures) are
sRGB-encoded, what a colour picker shows; the renderer shades in linear light; glTF's baseColorFactor
and COLOR_0 are linear (its baseColorTexture is sRGB-encoded), so the glTF reader and writer convert.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["linear_to_srgb", "srgb_to_linear"]

Array = NDArray[np.float64]


def srgb_to_linear(value: Array | Sequence[float]) -> Array:
    """sRGB-encoded values in [0, 1] -> linear light."""
    c = np.asarray(value, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(value: Array | Sequence[float]) -> Array:
    """Linear light in [0, 1] -> sRGB-encoded values (the inverse of `srgb_to_linear`)."""
    c = np.clip(np.asarray(value, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1.0 / 2.4) - 0.055)
