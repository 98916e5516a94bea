"""Which calibration pass a rig's keys compile in: the one-power pass where the chain is separable per
channel (gains and gammas alone), the whole chain otherwise. The pictures each pass draws are checked
against the formula by the read-back tests (test_display_calibration.py, test_calibration_deep.py)."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.gpu.calibration import ColourCorrection, EyeCalibration, PassCalibration, pass_calibration

GAINS = ColourCorrection(gain_rgb=(0.8, 0.9, 0.7))
GAMMAS = ColourCorrection(display_gamma=(2.0, 2.4, 1.8), target_gamma=2.2)
MATRIX = ColourCorrection(matrix=((0.95, 0.05, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)))
RESPONSE = ColourCorrection(response_codes=(0.0, 0.5, 1.0), response_luminance=((0, 0, 0), (0.2, 0.2, 0.2), (1, 1, 1)))


def _pass(
    left: ColourCorrection | None, right: ColourCorrection | None, crosstalk: float = 0.0, mode: str = "side-by-side"
) -> PassCalibration:
    return pass_calibration(
        mode,
        EyeCalibration(colour=left, crosstalk=(crosstalk,) * 3),
        EyeCalibration(colour=right, crosstalk=(crosstalk,) * 3),
    )


def test_gains_alone_compile_the_pass_without_a_power() -> None:
    calibration = _pass(GAINS, None)
    assert "SEPARABLE_LINEAR" in calibration.defines and "SEPARABLE" not in calibration.defines
    np.testing.assert_allclose(calibration.uniforms["code_scale"][0], np.array([0.8, 0.9, 0.7]) ** (1 / 2.2))
    np.testing.assert_allclose(calibration.uniforms["code_scale"][1], (1.0, 1.0, 1.0))


def test_gammas_compile_one_power_per_channel() -> None:
    calibration = _pass(GAMMAS, GAINS)
    assert "SEPARABLE" in calibration.defines
    np.testing.assert_allclose(calibration.uniforms["code_power"][0], (2.2 / 2.0, 2.2 / 2.4, 2.2 / 1.8))
    np.testing.assert_allclose(calibration.uniforms["code_power"][1], (1.0, 1.0, 1.0))


@pytest.mark.parametrize(
    ("left", "right", "crosstalk"),
    [(MATRIX, None, 0.0), (RESPONSE, GAINS, 0.0), (GAINS, GAINS, 0.03)],
    ids=["matrix", "response", "crosstalk"],
)
def test_the_whole_chain_where_it_is_not_separable(
    left: ColourCorrection, right: ColourCorrection | None, crosstalk: float
) -> None:
    calibration = _pass(left, right, crosstalk)
    assert "CALIBRATED" in calibration.defines
    assert not {"SEPARABLE", "SEPARABLE_LINEAR"} & set(calibration.defines)
    assert "code_scale" not in calibration.uniforms


def test_the_separable_pass_shows_what_the_whole_chain_computes() -> None:
    """The uniforms of the one-power pass give the formula's codes (the flat colours `shown` draws)."""
    calibration = _pass(GAMMAS, GAINS)
    for eye in (0, 1):
        for value in [(0.0, 0.5, 1.0), (0.25, 0.75, 0.1)]:
            scale = np.asarray(calibration.uniforms["code_scale"][eye])
            power = np.asarray(calibration.uniforms["code_power"][eye])
            np.testing.assert_allclose(
                np.minimum(1.0, scale * np.asarray(value) ** power), calibration.shown(eye, value, value), atol=1e-12
            )
