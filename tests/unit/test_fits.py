import numpy as np
import pytest

from granchain.analysis import fits


@pytest.mark.parametrize("b", [-0.25, -0.0833, 0.1667, 1 / 3])
def test_recovers_planted_exponent(b):
    rng = np.random.default_rng(7)
    h = np.geomspace(10, 3000, 30)
    noise = 1e-3
    y = 2.5 * h ** b * np.exp(noise * rng.standard_normal(h.size))
    f = fits.fit(h, y, 10, 3000)
    # stderr of a slope: noise / sqrt(sum (ln h - mean)^2); the estimate must sit within 4 of them
    expected = noise / np.sqrt(np.sum((np.log(h) - np.log(h).mean()) ** 2))
    assert f["stderr"] == pytest.approx(expected, rel=0.5)
    assert abs(f["exponent"] - b) < 4 * expected
    assert f["prefactor"] == pytest.approx(2.5, rel=1e-2)
    assert f["fit_range"] == [10.0, 3000.0] and f["points"] == 30


def test_exact_power_law_has_no_error():
    h = np.geomspace(1, 1e4, 40)
    f = fits.fit(h, 3 * h ** -0.25, 1, 1e4)
    assert f["exponent"] == pytest.approx(-0.25, abs=1e-13)
    assert f["stderr"] < 1e-12 and f["systematic"] < 1e-12


def test_systematic_sees_curvature():
    # a crossover between two power laws: moving the range must change the slope
    h = np.geomspace(10, 3000, 40)
    y = h ** -0.25 * (1 + (100 / h))
    f = fits.fit(h, y, 10, 3000)
    assert f["systematic"] > 0.01


def test_too_few_points_is_none():
    assert fits.fit([1, 2, 3], [1, 2, 3], 1, 3) is None
    assert fits.fit(np.arange(1, 10.0), np.full(9, np.nan), 1, 9) is None
