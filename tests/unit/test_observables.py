import numpy as np
import pytest

from granchain.analysis import observables


def test_leading_peak_is_refined_between_samples():
    dt = 2 * np.pi / 16                       # 16 samples per period, as the scenes sample
    t = np.arange(0, 40) * dt
    t0 = 7.3 * dt                              # peak between samples
    y = np.exp(-0.5 * ((t - t0) / 1.2) ** 2)
    i, off, height = observables.leading_peak(y)
    assert (t[i] + off * dt) == pytest.approx(t0, abs=1e-3 * dt)
    assert height == pytest.approx(1.0, abs=1e-4)


def test_leading_not_largest_peak():
    t = np.linspace(0, 10, 1001)
    y = 0.6 * np.exp(-((t - 2) ** 2) / 0.1) + 1.0 * np.exp(-((t - 6) ** 2) / 0.1)
    i, off, height = observables.leading_peak(y)
    assert t[i] == pytest.approx(2.0, abs=0.01) and height == pytest.approx(0.6, rel=1e-3)


def test_peak_at_record_end_is_not_a_peak():
    y = np.linspace(0, 1, 50)
    assert observables.leading_peak(y)[0] == -1


def test_lobe_width_is_fwhm():
    n = np.arange(1, 2001, dtype=float)
    sigma, centre = 12.0, 1500.3
    v = np.exp(-0.5 * ((n - centre) / sigma) ** 2) + 0.3 * np.exp(-0.5 * ((n - 1300) / 20) ** 2)
    depth, width = observables.lobe_width(v)
    # FWHM of a Gaussian is 2 sqrt(2 ln 2) sigma; linear interpolation of the half-height
    # crossings is good to (spacing/sigma)^2 ~ 1e-2 of a grain
    assert width == pytest.approx(2 * np.sqrt(2 * np.log(2)) * sigma, abs=0.05)
    assert depth == pytest.approx(centre, abs=0.05)


def test_measure_probes_on_a_travelling_pulse():
    # a pulse v(h, t) = A h^-1/4 f((t - h/c)/T) with known speed and height
    c, dt = 50.0, 0.01
    t = np.arange(0, 3000) * dt
    grain = np.array([10, 20, 40, 80, 160, 320, 640, 1280])
    amp = grain ** -0.25
    v = amp * np.exp(-0.5 * ((t[:, None] - grain / c - 1.0) / 0.2) ** 2)
    pk = observables.measure_probes(t, grain, v, np.cumsum(v, axis=0) * dt, 1.0)
    np.testing.assert_allclose(pk.v_peak, amp, rtol=1e-5)
    np.testing.assert_allclose(pk.t_peak, grain / c + 1.0, atol=1e-5)
    np.testing.assert_allclose(pk.speed[1:-1], c, rtol=1e-6)
    # half height is sqrt(2 ln 2) widths before the peak
    np.testing.assert_allclose(pk.rise_time, 0.2 * np.sqrt(2 * np.log(2)), rtol=1e-4)


def test_quiet_chain_measures_nothing():
    t = np.arange(100) * 0.1
    pk = observables.measure_probes(t, np.array([1, 2]), np.zeros((100, 2)), np.zeros((100, 2)), 0.0)
    assert np.all(np.isnan(pk.v_peak)) and np.all(np.isnan(pk.speed))


def test_second_leading_peak_follows_the_first_trough():
    t = np.linspace(0, 20, 4001)
    y = np.exp(-0.1 * t) * np.sin(t)           # crests at t = atan(10) + 2 pi k
    i, off, h = observables.leading_peak(y)
    k, off2, h2 = observables.next_peak(y, i)
    crest = np.arctan(10.0) + 2 * np.pi
    assert t[k] + off2 * (t[1] - t[0]) == pytest.approx(crest, abs=1e-4)
    assert h2 == pytest.approx(np.exp(-0.1 * crest) * np.sin(crest), rel=1e-6)
    assert observables.next_peak(y[:1200], i)[0] == -1    # record ends before the next crest


def test_crosscheck_allows_the_noise_floor_but_not_more():
    from granchain.analysis import crosscheck
    from granchain.engines.trajectory import Trajectory
    t = np.arange(50) * 0.1
    v = 1e-6 * np.exp(-((t[:, None] - 2.0) ** 2))               # a weak signal at one probe
    empty = np.zeros((0, 3))

    def traj(vel):
        return Trajectory(t, np.array([5]), vel, np.zeros_like(vel), np.zeros(0), empty)
    # the floor (1e-10) is 1e-4 of this peak: a tolerance of 2e-4 can be resolved
    ok = crosscheck.compare(traj(v + 5e-11), traj(v), 1e-6, 2e-4)     # under 2e-10 + 1e-10
    bad = crosscheck.compare(traj(v + 5e-10), traj(v), 1e-6, 2e-4)
    assert ok["status"] == "passed" and bad["status"] == "failed"
    assert ok["max_rel_velocity_diff"] == pytest.approx(5e-5)
    # a tolerance of 2e-5 cannot be: the same difference is then no pass
    blind = crosscheck.compare(traj(v + 5e-11), traj(v), 1e-6, 2e-5)
    assert blind["status"] == "unresolved"
