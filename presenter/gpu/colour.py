"""Colour maths the shaders use, computed on the CPU: YUV->RGB matrices and anaglyph matrices.

`yuv_to_rgb(matrix, range, bits)` returns (M, offset) such that, for n-bit codes as values in
[0, 1] (code / (2^n - 1): code / 255 for 8 bits), `rgb = M @ (y, u, v) + offset`, derived from the
standard's luma coefficients (Kr, Kb) and ITU-T H.273's code levels for n bits, k = 2^(n - 8):
limited luma 16k-235k, chroma 16k-240k around 128k; full (2^n - 1) · E, chroma around 2^(n - 1). The
two ranges scale differently with n: a 10-bit full-range white is 1023, not 4 · 255.

Anaglyph matrices map (left rgb, right rgb) to the output rgb: `out = L @ left + R @ right`, clamped to
[0, 1]. As in FFmpeg's `stereo3d` filter and Bino they act on the gamma-encoded values.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from presenter.media.frames import ColorMatrix, ColorRange

__all__ = ["ANAGLYPH_MODES", "AnaglyphMode", "anaglyph_channels", "anaglyph_matrices", "glsl_mat3", "yuv_to_rgb"]

AnaglyphMode = Literal["dubois", "red-cyan", "green-magenta", "green-magenta-dubois", "amber-blue", "amber-blue-dubois"]
ANAGLYPH_MODES: tuple[AnaglyphMode, ...] = (
    "dubois", "red-cyan", "green-magenta", "green-magenta-dubois", "amber-blue", "amber-blue-dubois",
)  # fmt: skip

_LUMA_COEFFICIENTS: dict[str, tuple[float, float]] = {"bt601": (0.299, 0.114), "bt709": (0.2126, 0.0722)}

# Dubois' least-squares matrices (E. Dubois, "A projection method to generate anaglyph stereo images",
# ICASSP 2001; the values his web page publishes for red-cyan, green-magenta and amber-blue glasses;
# FFmpeg's stereo3d filter uses the same): (left, right), out = L @ left + R @ right.
_DUBOIS: dict[str, tuple[np.ndarray, np.ndarray]] = {
    "dubois": (
        np.array([[0.456, 0.500, 0.176], [-0.040, -0.038, -0.016], [-0.015, -0.021, -0.005]]),
        np.array([[-0.043, -0.088, -0.002], [0.378, 0.734, -0.018], [-0.072, -0.113, 1.226]]),
    ),
    "green-magenta-dubois": (
        np.array([[-0.062, -0.158, -0.039], [0.284, 0.668, 0.143], [-0.015, -0.027, 0.021]]),
        np.array([[0.529, 0.705, 0.024], [-0.016, -0.015, -0.065], [0.009, 0.075, 0.937]]),
    ),
    "amber-blue-dubois": (
        np.array([[1.062, -0.205, 0.299], [-0.026, 0.908, 0.068], [-0.038, -0.173, 0.022]]),
        np.array([[-0.016, -0.123, -0.017], [0.006, 0.062, -0.017], [0.094, 0.185, 0.911]]),
    ),
}
# plain colour anaglyphs: each output channel from the eye whose filter passes it
_PLAIN: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "red-cyan": ((1.0, 0.0, 0.0), (0.0, 1.0, 1.0)),
    "green-magenta": ((0.0, 1.0, 0.0), (1.0, 0.0, 1.0)),
    "amber-blue": ((1.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
}


def yuv_to_rgb(matrix: ColorMatrix, color_range: ColorRange, bits: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """(M (3, 3), offset (3,)) with rgb = M @ yuv + offset, yuv as `bits`-bit code / (2^bits - 1)."""
    if matrix not in _LUMA_COEFFICIENTS:
        raise ValueError(f"colour matrix {matrix!r}: expected one of {', '.join(_LUMA_COEFFICIENTS)}")
    if color_range not in ("full", "limited"):
        raise ValueError(f"colour range {color_range!r}: expected full or limited")
    if bits not in (8, 10, 12):
        raise ValueError(f"YUV samples of {bits} bits: expected 8, 10 or 12")
    kr, kb = _LUMA_COEFFICIENTS[matrix]
    kg = 1.0 - kr - kb
    # (y, cb, cr) from t = code / (2^bits - 1): y = sy * t + oy, c = sc * t + oc
    top, k = float((1 << bits) - 1), float(1 << (bits - 8))
    if color_range == "full":
        sy, oy, sc, oc = 1.0, 0.0, 1.0, -(1 << (bits - 1)) / top
    else:
        sy, oy, sc, oc = top / (219.0 * k), -16.0 / 219.0, top / (224.0 * k), -128.0 / 224.0
    # rgb from (y, cb, cr)
    from_ycc = np.array(
        [
            [1.0, 0.0, 2.0 * (1.0 - kr)],
            [1.0, -2.0 * kb * (1.0 - kb) / kg, -2.0 * kr * (1.0 - kr) / kg],
            [1.0, 2.0 * (1.0 - kb), 0.0],
        ]
    )
    scale = np.diag([sy, sc, sc])
    offset_ycc = np.array([oy, oc, oc])
    return from_ycc @ scale, from_ycc @ offset_ycc


def anaglyph_matrices(
    mode: AnaglyphMode, *, gains: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(L, R), each (3, 3): out = clip(L @ left_rgb + R @ right_rgb, 0, 1).

    `gains` (left, right) scale each eye's contribution per output channel (red, green, blue), to match
    a pair of glasses' filters; None: 1.
    """
    if mode in _DUBOIS:
        left, right = (m.copy() for m in _DUBOIS[mode])
    elif mode in _PLAIN:
        left, right = (np.diag(d) for d in _PLAIN[mode])
    else:
        raise ValueError(f"anaglyph {mode!r}: expected one of {', '.join(ANAGLYPH_MODES)}")
    if gains is not None:
        left, right = np.diag(gains[0]) @ left, np.diag(gains[1]) @ right
    return left, right


def anaglyph_channels(mode: AnaglyphMode) -> tuple[int, int]:
    """(a colour channel the left eye's filter passes, one the right eye's passes): 0 red, 1 green, 2 blue.
    Reading a black-and-white image through one channel shows that eye's picture (tag read-back)."""
    glasses = mode.removesuffix("-dubois")
    return {"dubois": (0, 1), "red-cyan": (0, 1), "green-magenta": (1, 0), "amber-blue": (0, 2)}[glasses]


def glsl_mat3(matrix: np.ndarray) -> tuple[float, ...]:
    """A row-major numpy (3, 3) as the 9 column-major floats a GLSL mat3 uniform takes."""
    return tuple(float(value) for value in np.asarray(matrix, dtype=float).T.ravel())
