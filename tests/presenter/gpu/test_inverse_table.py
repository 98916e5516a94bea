"""The inverted display transfer as the pass samples it (presenter.gpu.inverse_table; the pass computes
`sample`, which the readback tests hold it to): within 1 code of 16 bits (so of 8 bits too) of the
exact inverse for measured responses and gammas, checked at random points and at every measured row,
independently of the table's own error estimate."""

from __future__ import annotations

import numpy as np
import pytest

from presenter.gpu.inverse_table import TOLERANCE, gamma_table, response_table, sample, table_error

CODE_16 = 1.0 / 65535.0


def _measured(gammas: tuple[float, float, float], rows: int, black: float) -> tuple[np.ndarray, np.ndarray]:
    codes = np.linspace(0.0, 1.0, rows)
    luminance = black + np.stack([codes**g for g in gammas], axis=-1)
    return codes, (luminance - luminance[0]) / (luminance[-1] - luminance[0])


RESPONSES = {
    "2 rows (linear)": _measured((1.0, 1.0, 1.0), 2, 0.0),
    "9 rows": _measured((2.6, 2.3, 1.9), 9, 0.0125),
    "33 rows": _measured((2.2, 2.0, 2.5), 33, 0.002),
    "256 rows with a black level": _measured((2.25, 2.2, 2.35), 256, 0.003),
    "4096 rows, gamma 2.2": _measured((2.2, 2.2, 2.2), 4096, 0.0),
    "4096 rows, gamma 3 and 1": _measured((3.0, 1.0, 1.8), 4096, 0.0),
}


@pytest.mark.parametrize("name", list(RESPONSES))
def test_a_measured_response_is_inverted_within_one_code_of_16_bits(name: str) -> None:
    codes, luminance = RESPONSES[name]
    table = response_table(codes, luminance)
    rng = np.random.default_rng(5)
    for channel in range(3):
        x = np.concatenate([rng.random(200_000), rng.random(50_000) * 1e-3, luminance[:, channel], [0.0, 1.0]])
        exact = np.interp(x, luminance[:, channel], codes)
        assert np.abs(sample(table, x, channel) - exact).max() <= CODE_16
    assert table_error(codes, luminance) <= TOLERANCE


@pytest.mark.parametrize("gamma", [0.1, 1.0, 1.8, 2.2, 2.6, 3.3, 4.0])
def test_a_gamma_is_inverted_within_one_code_of_16_bits(gamma: float) -> None:
    table = gamma_table((gamma, gamma, gamma))
    x = np.concatenate([np.random.default_rng(6).random(200_000), np.geomspace(1e-12, 1.0, 10_000)])
    assert np.abs(sample(table, x, 1) - x ** (1.0 / gamma)).max() <= CODE_16


def test_rows_closer_than_a_cell_are_measured_beyond_the_tolerance() -> None:
    # two rows inside one cell of the table with a sharp bend between them: the table keeps one bend
    codes = np.array([0.0, 0.1, 0.9, 1.0])
    luminance = np.tile(np.array([[0.0], [0.3], [0.300001], [1.0]]), (1, 3))
    error = table_error(codes, luminance)
    x = np.concatenate([np.linspace(0.0, 1.0, 2_000_001), np.linspace(0.2999, 0.3002, 200_001)])
    true_error = np.abs(sample(response_table(codes, luminance), x, 0) - np.interp(x, luminance[:, 0], codes)).max()
    assert error > TOLERANCE and abs(error - true_error) < 0.05 * true_error
