"""The shaders' colour matrices against the standards' published constants."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.gpu.colour import anaglyph_matrices, glsl_mat3, yuv_to_rgb

# The familiar 8-bit conversion constants (ITU-R BT.601 / BT.709, JFIF for full-range BT.601).
TEXTBOOK = {
    ("bt601", "limited"): [[1.164, 0.0, 1.596], [1.164, -0.392, -0.813], [1.164, 2.017, 0.0]],
    ("bt709", "limited"): [[1.164, 0.0, 1.793], [1.164, -0.213, -0.533], [1.164, 2.112, 0.0]],
    ("bt601", "full"): [[1.0, 0.0, 1.402], [1.0, -0.344136, -0.714136], [1.0, 1.772, 0.0]],
}


@pytest.mark.parametrize(("matrix", "color_range"), list(TEXTBOOK))
def test_yuv_matrix_matches_the_published_constants(matrix: str, color_range: str) -> None:
    m, _ = yuv_to_rgb(matrix, color_range)
    assert np.allclose(m, TEXTBOOK[(matrix, color_range)], atol=1.5e-3)


@pytest.mark.parametrize("matrix", ["bt601", "bt709"])
@pytest.mark.parametrize(
    ("color_range", "black", "white"),
    [("limited", (16, 128, 128), (235, 128, 128)), ("full", (0, 128, 128), (255, 128, 128))],
)
def test_black_and_white_codes_map_to_0_and_1(matrix: str, color_range: str, black: tuple, white: tuple) -> None:
    m, offset = yuv_to_rgb(matrix, color_range)
    assert np.allclose(m @ (np.array(black) / 255) + offset, 0.0, atol=1e-9)
    assert np.allclose(m @ (np.array(white) / 255) + offset, 1.0, atol=1e-9)


@pytest.mark.parametrize("matrix", ["bt601", "bt709"])
@pytest.mark.parametrize("bits", [10, 12])
@pytest.mark.parametrize("color_range", ["limited", "full"])
def test_deep_codes_take_the_h273_levels_of_their_bits(matrix: str, color_range: str, bits: int) -> None:
    """ITU-T H.273 for n-bit codes: limited black 16k, white 235k, chroma 128k (k = 2^(n-8)); full
    black 0, white 2^n - 1 (a 10-bit white is 1023, not 4 * 255), chroma 2^(n-1); a code c as
    c / (2^n - 1)."""
    k, top = 1 << (bits - 8), (1 << bits) - 1
    black, white, grey = (
        ((16 * k, 128 * k, 128 * k), (235 * k, 128 * k, 128 * k), 16 * k + 219 * k // 2)
        if color_range == "limited"
        else ((0, 1 << (bits - 1), 1 << (bits - 1)), (top, 1 << (bits - 1), 1 << (bits - 1)), top // 2)
    )
    m, offset = yuv_to_rgb(matrix, color_range, bits)
    assert np.allclose(m @ (np.array(black) / top) + offset, 0.0, atol=1e-9)
    assert np.allclose(m @ (np.array(white) / top) + offset, 1.0, atol=1e-9)
    luma = (grey - black[0]) / (white[0] - black[0])
    assert np.allclose(m @ (np.array((grey, *black[1:])) / top) + offset, luma, atol=1e-9)


def test_bad_colour_options_are_refused() -> None:
    with pytest.raises(ValueError, match="YUV samples of 9 bits: expected 8, 10 or 12"):
        yuv_to_rgb("bt601", "full", 9)
    with pytest.raises(ValueError, match="colour matrix 'bt2020': expected one of bt601, bt709"):
        yuv_to_rgb("bt2020", "full")
    with pytest.raises(ValueError, match="colour range 'tv': expected full or limited"):
        yuv_to_rgb("bt601", "tv")
    with pytest.raises(ValueError, match="anaglyph 'blue-yellow': expected one of dubois, red-cyan, green-magenta"):
        anaglyph_matrices("blue-yellow")  # type: ignore[arg-type]


def test_anaglyph_matrices() -> None:
    left, right = anaglyph_matrices("red-cyan")
    grey_left, grey_right = np.full(3, 0.25), np.full(3, 0.75)
    assert np.allclose(left @ grey_left + right @ grey_right, [0.25, 0.75, 0.75])
    left, right = anaglyph_matrices("dubois")
    assert left[0].tolist() == [0.456, 0.500, 0.176]
    assert right[2].tolist() == [-0.072, -0.113, 1.226]


def test_glsl_mat3_is_column_major() -> None:
    assert glsl_mat3(np.arange(9.0).reshape(3, 3)) == (0.0, 3.0, 6.0, 1.0, 4.0, 7.0, 2.0, 5.0, 8.0)
