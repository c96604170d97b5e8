"""Local exponents, the Airy front's theory and the displacement peak's definitions,
against closed forms."""

import math

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.analysis import definitions, local
from granchain.model import theory

H = np.geomspace(10.0, 1e5, 81)      # 20 per decade, as a long chain's probes


def test_planted_exponent_is_recovered_everywhere():
    d, a, e = local.local_exponents(H, 7.0 * H ** -0.25)
    assert len(d) > 60
    # a pure power law is a straight line in log-log: only rounding of the logs remains
    assert np.max(np.abs(a + 0.25)) < 1e-12
    assert np.max(e) < 1e-12


def test_curved_law_follows_the_analytic_local_exponent():
    # y = h**b (1 + c h**-1/2): d ln y / d ln h = b - (c/2) x / (1 + c x), x = h**-1/2
    b, c = -0.25, 0.8
    d, a, _ = local.local_exponents(H, H ** b * (1.0 + c * H ** -0.5))
    x = d ** -0.5
    exact = b - 0.5 * c * x / (1.0 + c * x)
    # a least-squares slope over a symmetric window of half-width L = ln 1.5 in ln h
    # misses the exact slope by ~ alpha''(ln h) L**2 / 6 ~ (c/8) x L**2 <= 5e-4 at h >= 10
    assert np.max(np.abs(a - exact)) < 5e-4
    # and it converges where the curvature goes: at h >= 1e3 the bound is 2e-4
    assert np.max(np.abs((a - exact)[d >= 1e3])) < 2e-4


def test_ends_are_dropped_not_biased():
    d, _, _ = local.local_exponents(H, H ** 0.3)
    # a point needs half its window's span of data beyond it on both sides
    assert d.min() >= 10.0 * math.sqrt(local.WINDOW) * (1 - 1e-9)
    assert d.max() <= 1e5 / math.sqrt(local.WINDOW) * (1 + 1e-9)


def test_stderr_describes_the_scatter():
    # multiplicative noise of 1 %: the reported error of each local slope should
    # match the spread of the slopes over independent draws (within a factor 1.5:
    # each window holds ~8 points, so a single error estimate scatters by ~25 %)
    rng = np.random.default_rng(12345)
    slopes, errors = [], []
    for _ in range(200):
        y = H ** -0.25 * np.exp(0.01 * rng.standard_normal(len(H)))
        _, a, e = local.local_exponents(H, y)
        slopes.append(a)
        errors.append(e)
    spread = np.std(np.array(slopes), axis=0)
    typical = np.sqrt(np.mean(np.array(errors) ** 2, axis=0))
    assert np.all(typical / spread > 1 / 1.5) and np.all(typical / spread < 1.5)


def test_drift_is_the_spread_over_the_range():
    assert local.drift(H, H ** -0.1, 100, 1e4)["drift"] < 1e-12
    y = H ** -0.25 * (1.0 + 0.8 * H ** -0.5)
    got = local.drift(H, y, 100, 1e4)
    d, a, _ = local.local_exponents(H[(H >= 100) & (H <= 1e4)], y[(H >= 100) & (H <= 1e4)])
    assert got["drift"] == pytest.approx(a.max() - a.min(), abs=1e-15)
    # analytic spread between the window centres (~122 and ~8200): 0.0274
    x = np.array([d.min(), d.max()]) ** -0.5
    exact = 0.4 * x / (1 + 0.8 * x)
    assert got["drift"] == pytest.approx(exact[0] - exact[1], abs=1e-3)
    assert math.isnan(local.drift(H, y, 100, 110)["drift"])   # too few points


def test_window_must_widen():
    with pytest.raises(ValueError, match="window"):
        local.local_exponents(H, H, window=1.0)


def test_empty_and_bad_points_are_skipped():
    y = H ** -0.25
    y[::3] = np.nan
    d, a, _ = local.local_exponents(H, y)
    assert len(d) > 40 and np.max(np.abs(a + 0.25)) < 1e-12
    assert len(local.local_exponents(H[:2], H[:2])[0]) == 0


# -- the Airy front ---------------------------------------------------------------

@pytest.mark.parametrize("p", [1.1, 1.2, 1.5, 2.0, 2.5])
def test_flat_source_front_has_the_papers_exponents(p):
    # for p < 3 the Airy front's deep limit and Sec. III's saddle point agree exactly
    front, saddle = theory.front_exponents(p), theory.weak_exponents(p)
    for q in theory.AIRY_QUANTITIES:
        assert front[q] == pytest.approx(saddle[q], abs=1e-15)


def test_uniform_chain_source_is_flat():
    # p = 1: equal springs, an impulse's spectrum is flat (the Bessel solution)
    assert theory.continuum_source_power(1.0) == 0.0
    assert theory.continuum_source_power(1.5) == pytest.approx(0.1)


def test_airy_numbers():
    shape = theory.airy_shape()
    from scipy import special
    # the constants are Ai's stationary points to the digits given (A&S Table 10.13)
    for x in (theory.AIRY_FIRST_MAX, theory.AIRY_SECOND_MAX):
        assert abs(special.airy(x)[1]) < 1e-12
    assert abs(special.airy(theory.AIRY_FIRST_ZERO)[0]) < 1e-12
    # A&S: Ai(a'_1) = 0.5356566560, Ai(a'_3) = 0.3804065
    assert shape["first_value"] == pytest.approx(0.5356566560, abs=1e-9)
    assert shape["peak_ratio"] == pytest.approx(0.3804065 / 0.5356566560, abs=1e-7)
    # integral of Ai over the whole line is 1; the first lobe's share exceeds it
    assert 1.0 < shape["lobe_area"] < 1.5
    assert 0 < shape["rise"] < shape["fwhm"]


@pytest.mark.parametrize("p", [1.2, 1.5, 2.0])
def test_front_curves_approach_their_deep_exponents(p):
    st = plan(Scene(grains=100_000, p=p, engine="reference")).statics
    curves = theory.front_curves(st.overlaps, st.eta, st.mass, p)
    h = curves["h"][1:]                           # s = 0 at grain 1
    curves = {k: v[1:] for k, v in curves.items()}
    deep = theory.front_exponents(p)
    for q in ("velocity", "displacement", "rise_time", "width"):
        a = np.gradient(np.log(curves[q]), np.log(h))
        # D = sum of c**-3 ~ h**(1 - 3 beta/2) + const: the constant's share falls as
        # h**-(1 - 3 beta/2) (h**-1/4 at p = 2), so the bound loosens with p
        tol = {1.2: 2e-4, 1.5: 1e-3, 2.0: 6e-3}[p]
        assert a[90_000] == pytest.approx(deep[q], abs=tol)
        assert abs(a[90_000] - deep[q]) < abs(a[900] - deep[q]) or q == "displacement"
    # the displacement's front has no D: c**-1/2 is a power law of the static chain
    a = np.gradient(np.log(curves["displacement"]), np.log(h))
    assert np.max(np.abs(a[10:-10] - deep["displacement"])) < 1e-9


def test_continuum_source_moves_velocity_and_displacement_alike():
    p = 1.5
    flat, source = theory.front_exponents(p), theory.front_exponents(p, 0.1)
    shift = -0.1 * (1 - 1.5 * (1 - 1 / p)) / 3
    assert source["velocity"] - flat["velocity"] == pytest.approx(shift)
    assert source["displacement"] - flat["displacement"] == pytest.approx(shift)
    assert source["rise_time"] == flat["rise_time"] and source["width"] == flat["width"]


# -- definitions of the displacement peak ---------------------------------------------

def _pulse(n=4000):
    """v: a positive lobe then a smaller negative one; psi its integral; a force
    that follows v on a static load of 3."""
    t = np.linspace(0.0, 40.0, n)
    v = np.exp(-((t - 10.0) / 2.0) ** 2) - 0.5 * np.exp(-((t - 16.0) / 2.0) ** 2)
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    return t, v, psi, 3.0 + 2.0 * v


def test_definitions_on_a_known_pulse():
    t, v, psi, force = _pulse()
    got = definitions.probe(v, psi, force)
    top = float(np.max(psi))
    # psi rises while v > 0: its first maximum is where v first falls through zero; the
    # largest sample misses the vertex (which first_max refines) by up to
    # |psi''| dt**2 / 8 ~ 1e-5 of it here
    assert got["first_max"] == pytest.approx(top, rel=1e-5)
    assert got["first_max_any"] == pytest.approx(top, rel=1e-5)
    assert got["record_max"] == top
    # lobe_end interpolates psi linearly between samples: O(dt**2) of the curvature
    assert got["lobe_end"] == pytest.approx(top, rel=1e-5)
    assert got["zero_lobe_max"] == top            # psi never returns below zero
    assert np.isnan(got["half_swing"])            # psi falls to a plateau: no minimum
    assert got["compression"] == pytest.approx(2.0 * np.max(v), rel=1e-5)   # vertex, as above


def test_half_swing_of_an_oscillation():
    t, v, psi, force = _pulse()
    v = v + 0.3 * np.exp(-((t - 22.0) / 2.0) ** 2)       # a third lobe: psi turns up again
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    got = definitions.probe(v, psi, None)
    low = psi[(t > 12) & (t < 22)].min()
    assert got["half_swing"] == pytest.approx(0.5 * (np.max(psi[t < 16]) - low), rel=1e-6)
    assert np.isnan(got["compression"])           # no force record


def test_definitions_part_ways_on_a_precursor():
    # a small early bump ahead of the main rise: first_max_any takes the bump,
    # first_max (half the record's maximum) skips it
    t, v, psi, force = _pulse()
    bump = 0.1 * np.max(psi) * np.exp(-((t - 3.0) / 0.5) ** 2)
    psi2 = psi + bump
    v2 = np.gradient(psi2, t)
    got = definitions.probe(v2, psi2, force)
    assert got["first_max_any"] < 0.2 * got["first_max"]
    assert got["first_max"] == pytest.approx(np.max(psi2), rel=1e-6)


def test_unreached_probe_is_empty():
    quiet = np.zeros((50, 2))
    out = definitions.measure(quiet, quiet, quiet, 1e-3)
    assert all(np.isnan(out[k]).all() for k in definitions.NAMES)


# -- deep limits ---------------------------------------------------------------------

def test_deep_limit_recovers_a_planted_approach():
    d = np.geomspace(30, 3e4, 50)
    got = local.deep_limit(d, -0.1 + 0.05 * (d / 1e3) ** -0.4)
    # an exact model: the fit is limited by its convergence tolerance only
    assert got["limit"] == pytest.approx(-0.1, abs=1e-6)
    assert got["lam"] == pytest.approx(0.4, abs=1e-4)
    assert got["systematic"] < 1e-6 and got["points"] > 20


def test_deep_limit_refuses_what_does_not_decay():
    d = np.geomspace(30, 3e4, 50)
    got = local.deep_limit(d, np.full(len(d), -0.25) + 1e-5 * np.sin(d))
    # no decay to fit: no limit rather than an arbitrary one (or, if the fit settles,
    # the constant itself)
    assert math.isnan(got["limit"]) or got["limit"] == pytest.approx(-0.25, abs=1e-4)
    assert math.isnan(local.deep_limit(d[:3], d[:3])["limit"])     # too few points


# -- the study's plans ------------------------------------------------------------

def test_crossings_interpolate_in_log_depth():
    from granchain.jobs.asymptotics.statements import crossings
    got = crossings(np.array([1.0, 10.0, 100.0]), np.array([0.0, 1.0, 0.0]), 0.5)
    assert got == pytest.approx([math.sqrt(10.0), math.sqrt(1000.0)])
    assert crossings(np.array([1.0, 10.0]), np.array([0.0, 0.1]), 0.5) == []


def test_study_probes_cover_every_decade():
    from granchain.jobs import asymptotics
    scene = Scene(grains=20_000, engine="reference")
    pl, own = asymptotics.scene_plan(scene, 16), plan(scene)
    probes = pl.schedule.probe_grains
    depth = own.schedule.measured_depth
    assert probes[0] == 1 and probes[-1] == depth and np.all(np.diff(probes) > 0)
    for lo in (1, 10, 100, 1000):      # 16 per decade; rounding to grains merges some of 1-9
        inside = ((probes >= lo) & (probes < 10 * lo)).sum()
        assert inside >= (8 if lo == 1 else 15)
    # the plan's own probes leave the first decades nearly empty
    assert ((own.schedule.probe_grains >= 10) & (own.schedule.probe_grains < 100)).sum() < 5
    snaps = pl.schedule.snapshot_steps
    assert snaps.min() >= 1 and snaps.max() <= pl.steps and len(snaps) > 40
    # everything else of the plan stays as the scene's plan has it
    assert pl.steps == own.steps and pl.dt == own.dt and pl.statics == own.statics
    assert asymptotics.key(pl) != asymptotics.key(asymptotics.scene_plan(scene, 12))
