import numpy as np
import pytest

from granchain.analysis import crossover


def test_local_exponent_of_a_power_law():
    h = np.geomspace(1, 1000, 20)
    d, a = crossover.local_exponent(h, 3 * h ** -0.25)
    np.testing.assert_allclose(a, -0.25, atol=1e-12)
    assert np.all((d > h[:-1]) & (d < h[1:]))


def test_crossover_depth_of_a_planted_crossover():
    # y = h^alpha_w for h >> hc, flat for h << hc: local exponent alpha_w * h / (h + hc)
    hc, aw = 150.0, -0.25
    h = np.geomspace(1, 1e5, 200)
    y = (1 + h / hc) ** aw
    d, a = crossover.local_exponent(h, y)
    # half the weak exponent exactly at h = hc; the discrete slope sits within a step
    assert crossover.crossover_depth(d, a, aw) == pytest.approx(hc, rel=0.02)


def test_no_crossover_is_nan():
    h = np.geomspace(1, 100, 10)
    assert np.isnan(crossover.crossover_depth(h, np.zeros(10), -0.25))
    assert np.isnan(crossover.crossover_depth(h, np.full(10, -0.25), -0.25))


def test_predicted_depth_scales_as_argued():
    p = 1.5
    ratio = crossover.predicted_depth(10.0, p, 5657, 1, 1) / crossover.predicted_depth(1.0, p, 5657, 1, 1)
    assert ratio == pytest.approx(10 ** (2 * p / (p + 1)))
