"""The colour fits against a simulated display: gamma within 0.02, a monotone table, crosstalk, bad readings."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.calibration.colour import calibrate_colour
from presenter.calibration.crosstalk import measure_crosstalk
from presenter.calibration.fit import fit_gamma, fit_response, isotonic
from presenter.calibration.readings import CHANNELS, plan_patches
from presenter.errors import CalibrationError
from tests.presenter.calibration.simulated import SimulatedDisplay


@pytest.mark.parametrize(("levels", "noise"), [(17, 0.01), (65, 0.02)])
def test_gamma_of_a_simulated_display_comes_back_within_0_02(levels: int, noise: float) -> None:
    """Over 3 gammas x 20 seeds x 6 channels, 95% of the fits are within 0.02 of the display's gamma and
    none is beyond 0.05, and they are not biased. Every fit within 0.02 is more than the readings hold:
    the fit's spread is a statistical limit (sd 0.0075 at 1% noise on 17 levels, 0.011 at 2% on 33),
    so a 2% photometer needs 65 levels (or averaged readings) for the same spread."""
    errors = []
    channels = ("red", "green", "blue")
    patches = plan_patches(levels=levels, channels=channels)
    for gamma in (1.8, 2.2, 2.6):
        display = SimulatedDisplay(gammas={"left": (gamma, gamma + 0.1, gamma - 0.1),
                                           "right": (gamma - 0.2, gamma, gamma + 0.2)}, noise=noise)  # fmt: skip
        for seed in range(20):
            result = calibrate_colour(display.read(patches, seed=seed), channels=channels, fit="gamma")
            for eye in ("left", "right"):
                errors.extend(np.array(result.gammas(eye)) - np.array(display.gammas[eye]))
    error = np.array(errors)
    assert len(error) == 360
    assert np.mean(np.abs(error) < 0.02) >= 0.95
    assert np.abs(error).max() < 0.05
    assert abs(error.mean()) < 0.003


@pytest.mark.parametrize("gamma", [1.8, 2.2, 2.6])
def test_gamma_of_a_noise_free_display_is_exact(gamma: float) -> None:
    display = SimulatedDisplay(gammas={"left": (gamma,) * 3, "right": (gamma + 0.3,) * 3}, noise=0.0)
    patches = plan_patches(levels=9, channels=CHANNELS)
    result = calibrate_colour(display.read(patches, seed=0), channels=CHANNELS, fit="gamma")
    assert result.gammas("left") == pytest.approx([gamma] * 3, abs=1e-4)
    assert result.gammas("right") == pytest.approx([gamma + 0.3] * 3, abs=1e-4)


def test_readings_that_fall_refuse_a_gamma_and_are_made_monotone_in_a_table() -> None:
    levels = np.arange(9) / 8
    luminance = 0.5 + 100.0 * levels**2.2
    luminance[6] = luminance[4]  # a fall of about 18% of the range
    with pytest.raises(CalibrationError, match=r"level 0\.750 falls 1[0-9]\.[0-9]% .* use --fit lut"):
        fit_gamma(levels, luminance, what="left eye red readings")
    table = fit_response(levels, luminance)
    assert table.values[0] == 0.0 and table.values[-1] == 1.0
    assert np.all(np.diff(table.values) > 0)
    assert table.pooled == 2  # levels 5 and 6 (the fall) pooled into their mean
    # the table follows the readings where they rise
    normalised = (luminance - luminance[0]) / (luminance[-1] - luminance[0])
    assert np.abs(table.values - normalised)[[0, 1, 2, 3, 4, 7, 8]].max() < 2e-3


def test_isotonic_regression_is_the_pooled_means() -> None:
    assert isotonic(np.array([1.0, 3.0, 2.0, 4.0, 0.0])).tolist() == pytest.approx([1.0, 2.25, 2.25, 2.25, 2.25])
    values = np.random.default_rng(0).normal(size=50)
    out = isotonic(values)
    assert np.all(np.diff(out) >= 0) and out.sum() == pytest.approx(values.sum())


def test_a_small_fall_is_reported_and_fitted_through() -> None:
    levels = np.arange(17) / 16
    luminance = 0.5 + 100.0 * levels**2.2
    luminance[2] = luminance[1] - 0.5  # 0.5% of the range: noise at the dim end
    fitted = fit_gamma(levels, luminance)
    assert abs(fitted.gamma - 2.2) < 0.05


def test_crosstalk_is_the_formula_of_the_readings() -> None:
    display = SimulatedDisplay(gammas={"left": (2.2,) * 3, "right": (2.4,) * 3}, noise=0.0,
                               crosstalk={"left": (0.02, 0.03, 0.05), "right": (0.01, 0.04, 0.0)})  # fmt: skip
    patches = plan_patches(levels=5, channels=CHANNELS)
    leaks = measure_crosstalk(display.read(patches, seed=0), CHANNELS)
    assert leaks["left"] == pytest.approx((0.02, 0.03, 0.05), abs=1e-12)
    assert leaks["right"] == pytest.approx((0.01, 0.04, 0.0), abs=1e-12)


def test_white_alone_gives_one_gamma_and_one_crosstalk() -> None:
    display = SimulatedDisplay(gammas={"left": (2.2,) * 3, "right": (2.2,) * 3}, noise=0.0,
                               crosstalk={"left": (0.03,) * 3, "right": (0.02,) * 3})  # fmt: skip
    patches = plan_patches(levels=9, channels=("white",))
    assert len(patches) == 2 * 9 + 2
    result = calibrate_colour(display.read(patches, seed=0), channels=("white",), fit="gamma")
    changes, remove = result.rig_changes({})
    assert changes["eyes.left.colour"]["gamma"] == pytest.approx(2.2, abs=0.01)
    assert changes["eyes.left"]["crosstalk"] == pytest.approx(0.03, abs=1e-5)
    assert remove["eyes.left.colour"] == ("response",)


@pytest.mark.parametrize(("share", "rule"), [(0.6, "0.6000"), (-0.05, "-0.0500")])
def test_a_crosstalk_out_of_the_key_range_is_refused(share: float, rule: str) -> None:
    display = SimulatedDisplay(gammas={"left": (2.2,) * 3, "right": (2.2,) * 3}, noise=0.0,
                               crosstalk={"left": (share, 0.0, 0.0), "right": (0.0,) * 3})  # fmt: skip
    patches = plan_patches(levels=3, channels=CHANNELS)
    with pytest.raises(
        CalibrationError, match=rf"left eye crosstalk \(red\): {rule}: expected a share from 0 to below 0.5"
    ):
        measure_crosstalk(display.read(patches, seed=0), CHANNELS)


def test_the_response_csv_is_monotone_from_0_to_1_per_channel() -> None:
    display = SimulatedDisplay(gammas={"left": (1.9, 2.2, 2.5), "right": (2.2,) * 3}, noise=0.01)
    patches = plan_patches(levels=17, channels=CHANNELS)
    result = calibrate_colour(display.read(patches, seed=3), channels=CHANNELS, fit="lut")
    lines = result.response_csv("left").splitlines()
    assert lines[0] == "code,r,g,b"
    table = np.array([[float(cell) for cell in line.split(",")] for line in lines[1:]])
    assert table[0].tolist() == [0.0, 0.0, 0.0, 0.0] and table[-1].tolist() == [1.0, 1.0, 1.0, 1.0]
    assert np.all(np.diff(table, axis=0) > 0)
    # each column is the simulated primary's curve (1% noise, black subtracted)
    for column, gamma in zip(table[:, 1:].T, (1.9, 2.2, 2.5), strict=True):
        assert np.abs(column - table[:, 0] ** gamma).max() < 0.03
