"""Edge cases in both engines, each against what must hold there: contacts
that open and close, the linear chain (p = 1) and its closed form, p close
to 1, p = 3, the horizontal chain's solitary wave, one grain on the floor and
two grains' normal modes."""

import math

import numpy as np
import pytest
from scipy.special import gamma

from granchain.analysis import observables
from granchain.engines import reference
from granchain.engines.lammps import log as lammps_log
from granchain.engines.lammps import names, script
from granchain.model import budget, contact, energy, theory
from granchain.model.plan import Plan, plan
from granchain.model.scene import Scene

from closed_forms import LINEAR, linear_closed_form, rel_diff, verlet_frequency, verlet_phase_bound
from spied_run import run


@pytest.fixture(scope="module")
def linear_run(tmp_path_factory):
    pl = plan(Scene(**LINEAR))
    return (pl, *run(pl, tmp_path_factory.mktemp("linear") / "run"))


def reference_energies(pl: Plan, steps) -> np.ndarray:
    """The reference's excess energy (energy.excess_energy) at the given steps,
    integrated as reference.run does (same start, same Verlet step)."""
    accel = reference.acceleration_function(pl)
    psi = reference.initial_displacement(pl)
    v = np.zeros(pl.grains)
    v[0] = pl.scene.v_impulse
    a = accel(psi, np.empty_like(psi))
    found = {0: float(energy.excess_energy(pl, psi, v))}
    wanted = {int(k) for k in steps}
    for k in range(1, max(wanted) + 1):
        reference.step_verlet(psi, v, a, accel, pl.dt)
        if k in wanted:
            found[k] = float(energy.excess_energy(pl, psi, v))
    return np.array([found[int(k)] for k in steps])


def test_gap_opens_and_closes_again_in_both_engines(tmp_path):
    """v_i = 10 on 100 grains: the top contact opens at t = 0.058, grain 1 flies
    freely for 1.48 time units (gravity brings it back), and the contact closes
    at t = 1.54. LAMMPS and the reference agree on the overlap to 8e-10 (of a
    gap of 0.27) and on velocity to 1.8e-9 relative."""
    s = Scene(p=1.5, grains=100, v_impulse=10.0)
    pl = plan(s)
    probes = pl.schedule.probe_grains
    assert probes[0] == 1 and probes[1] == 2 and not pl.bounds.contacts_stay_closed
    rec, lmp, ref = run(pl, tmp_path / "gap")
    assert rec.crosscheck["status"] == "passed"
    sample = lmp.time[1] - lmp.time[0]
    spans = []
    for traj in (lmp, ref):
        # the top contact's overlap, from the probe displacements (psi - psi(0); psi(0) is
        # the deck's rounding of the equilibrium, < 1e-16 here)
        overlap = pl.statics.overlaps[0] + traj.displacement[:, 0] - traj.displacement[:, 1]
        opened = int(np.argmax(overlap < 0.0))
        closed = opened + int(np.argmax(overlap[opened:] >= 0.0))
        assert 0 < opened < closed < len(overlap) - 1, "the contact must open, then close"
        assert overlap[:opened].min() >= 0.0 and overlap[opened:closed].max() < 0.0
        assert overlap[opened:closed].min() < -0.5 * pl.statics.overlaps[-1]   # a real gap
        spans.append((traj.time[opened], traj.time[closed]))
        # open, grain 1 is in free fall: velocity Verlet under a constant force is exact, so
        # v(t) = v(t_a) + g (t - t_a) holds to rounding (a step adds one rounding of ~1e-16
        # of |v| <= 0.8; 4800 steps: 5e-13; measured 6.9e-14). Any tension in the open
        # contact would bend this line.
        inside = slice(opened + 1, closed - 1)     # all steps between these samples are open
        t, v = traj.time[inside], traj.velocity[inside, 0]
        free = v[0] + s.gravity * (t - t[0])
        assert np.abs(v - free).max() <= 1e-12
    # the two engines see the same gap, to the sample
    assert abs(spans[0][0] - spans[1][0]) < 0.5 * sample
    assert abs(spans[0][1] - spans[1][1]) < 0.5 * sample


def test_linear_chain_matches_closed_form(linear_run):
    """LAMMPS and the reference against the Bessel closed form, until the floor's
    echo: 1.54e-3 relative (both; they agree to 1.2e-8), within Verlet's
    bound of 2.97e-3 at the scene's step (w dt = 0.0135, w T = 195)."""
    pl, rec, lmp, ref = linear_run
    assert rec.crosscheck["status"] == "passed"
    target = linear_closed_form(pl.scene, lmp.time, lmp.grain)
    for traj in (lmp, ref):
        assert rel_diff(traj.velocity, target).max() <= verlet_phase_bound(pl)


def test_p_close_to_one_follows_the_linear_chain(linear_run, tmp_path):
    """p = 1 + 1e-6 runs through the generic power law (np.power in the
    reference, a table with a zero slope at contact in LAMMPS).

    Its stiffness p eta delta**(p-1) differs from eta by at most
    eps = (p - 1)(1 + |ln delta|) = 7.6e-6 over the chain. As a change of
    frequency by eps / 2 at most, for a signal whose frequencies stay below
    2 w (so |dv/dt| <= 2 w max|v|, Bernstein), it moves velocities by at most
    eps w T relative: 1.5e-3 here. At p = 1's step the difference is measured
    at 1.79e-4 (both engines); against the closed form 1.39e-3.
    """
    pl1, _, lmp1, ref1 = linear_run
    s = Scene(**{**LINEAR, "p": 1.0 + 1e-6}, timestep=pl1.dt, duration=pl1.schedule.run_time)
    pl = plan(s)
    assert np.array_equal(pl.schedule.probe_grains, pl1.schedule.probe_grains)
    rec, lmp, ref = run(pl, tmp_path / "p1e-6")
    assert rec.crosscheck["status"] == "passed"
    assert np.array_equal(lmp.time, lmp1.time)
    k = contact.stiffness(pl.statics.overlaps, s.eta, s.p) / s.eta
    eps = float(np.abs(k - 1.0).max())
    w = math.sqrt(s.eta / s.mass)
    stiffness_bound = eps * w * pl.schedule.run_time
    target = linear_closed_form(s, lmp.time, lmp.grain)
    for traj, linear in ((lmp, lmp1), (ref, ref1)):
        change = rel_diff(traj.velocity, linear.velocity).max()
        assert 0.0 < change <= stiffness_bound
        assert rel_diff(traj.velocity, target).max() <= verlet_phase_bound(pl) + stiffness_bound


def test_p_1_05_crosscheck(tmp_path):
    """Measured: LAMMPS within 1.2e-8 of the reference (tolerance 3.5e-5)."""
    rec, _, _ = run(Scene(p=1.05, grains=200, v_impulse=1e-3), tmp_path / "p1.05")
    cc = rec.crosscheck
    assert cc["status"] == "passed" and cc["max_rel_velocity_diff"] <= cc["tolerance"]


@pytest.mark.parametrize("v_impulse", [1e-3, 10.0], ids=["weak", "strong"])
def test_p3_crosscheck_and_energy(tmp_path, v_impulse):
    """p = 3, 200 grains. Cross-check: 1.9e-8 (weak), 1.5e-11 (strong, contacts
    open all down the chain).

    Energy bound: for velocity Verlet a harmonic oscillator started by an
    impulse (x = 0) keeps E(t) - E(0) between 0 and (omega dt)**2 / 4 of E
    (exactly: the scheme conserves v**2 + omega**2 x**2 (1 - (omega dt)**2 / 4)).
    The fastest frequency the signal carries is the top contact's or the
    collision's, omega = 2 pi / plan.bounds.top_period. Measured |E - E0| / E_imp at
    the segment ends: weak 7.0e-6 (reference) and 1.07e-5 (LAMMPS) against the
    bound 1.6e-5; strong 1.12e-5 (both) against 1.8e-4. Over p = 1..3, weak
    and strong, the reference's largest error over the run is 0.12 to 0.80 of
    the bound, and pure dt**2 (halving the step quarters it, to 0.3%). LAMMPS
    sums absolute energies of ~2000 against an impulse's 5e-7 (weak), so its
    record is good to 16 ulps of that sum: 1.4e-5 of E_imp, added to its bound.
    LAMMPS against the reference: 3.7e-6 (weak, rounding) and 2.8e-12 (strong).
    """
    s = Scene(p=3.0, grains=200, v_impulse=v_impulse)
    pl = plan(s)
    assert pl.bounds.strongly_nonlinear == (v_impulse > 1.0)
    rec, _, _ = run(pl, tmp_path / "p3")
    cc = rec.crosscheck
    assert cc["status"] == "passed"
    steps, total, magnitude = lammps_log.read_log(rec.out / names.LOG)[:3]
    assert list(steps) == [0, *(r.end for segment in script.runs(pl) for r in segment)]
    e_imp = energy.impulse_energy(pl)
    bound = (2.0 * math.pi / pl.bounds.top_period * pl.dt) ** 2 / 4.0
    rounding = 16.0 * np.finfo(float).eps * float(np.max(magnitude)) / e_imp
    drift_lammps = (total - total[0]) / e_imp
    ref = reference_energies(pl, steps)
    assert ref[0] == pytest.approx(e_imp, rel=1e-12)            # the impulse, all of it
    drift_ref = (ref - ref[0]) / e_imp
    assert np.abs(drift_ref).max() <= bound
    assert np.abs(drift_lammps).max() <= bound + rounding
    # the two records agree to LAMMPS's rounding and to what the cross-check allows
    # (an energy is quadratic in velocity: twice its relative difference)
    assert np.abs(drift_lammps - drift_ref).max() <= rounding + 2.0 * cc["max_rel_velocity_diff"]


def test_horizontal_chain_solitary_wave_keeps_speed_and_height(tmp_path):
    """p = 3/2, v_i = 1, 300 grains, no gravity. Past grain 30 (the wave forms
    within ~20 grains) the leading peak is 0.681632 v_i at every probe to
    5e-7 relative, and the peak times lie on a line to 1.1e-7 (3e-5 of a
    sample interval): speed 26.6429 grains per unit time, 0.992 of
    Nesterenko's long-wave estimate for the measured peak velocity (the
    discrete chain's wave is a little slower than the continuum's).
    """
    s = Scene(p=1.5, grains=300, v_impulse=1.0, gravity=0.0)
    pl = plan(s)
    rec, lmp, ref = run(pl, tmp_path / "g0")
    assert rec.crosscheck["status"] == "passed"
    interval = pl.budget.sample_every * pl.dt
    samples = pl.bounds.top_period / interval        # samples per period of the collision
    # peak heights: the budget's sampling error, 3e-4 (16 / S)**4 = 8.9e-6 at S = 38.5
    height_tol = budget.sampling_error(samples)
    # peak times: the quartic's vertex is off by ~ interval (omega interval)**3 at most
    time_tol = interval * (2.0 * math.pi / samples) ** 3
    for traj in (lmp, ref):
        pk = observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement,
                                        s.v_impulse)
        formed = pk.depth >= 30
        assert formed.sum() >= 12 and np.isfinite(pk.v_peak[formed]).all()
        height = pk.v_peak[formed]
        assert (height.max() - height.min()) / height.mean() <= height_tol
        line = np.polyfit(pk.depth[formed], pk.t_peak[formed], 1)
        assert np.abs(pk.t_peak[formed] - np.polyval(line, pk.depth[formed])).max() <= time_tol
        speed = 1.0 / line[0]
        estimate = theory.solitary_speed(float(height.mean()), s.p, s.eta, s.mass)
        assert abs(speed / estimate - 1.0) <= 0.02


def test_one_grain_on_the_floor_spring(tmp_path):
    """p = 1, g = 1, weak: a harmonic oscillator on the floor's spring,
    v(t) = v_i cos(w t), w = sqrt(eta / m). Velocity Verlet's solution from an
    impulse is v_i cos(w~ t) exactly, w~ = (2/dt) asin(w dt / 2). Measured:
    the reference matches it to 1.5e-14 of v_i, LAMMPS to 5.4e-11 (its spline
    of F/r against r**2 is not exact for a linear law); allowed 1e-9. Against
    the continuous closed form both are within |cos a - cos b| <= |a - b|, i.e.
    |w~ - w| T v_i = 5.74e-4 v_i (measured 5.64e-4: where sin(w t) = +-1 near
    the end the bound is reached; 1% on it for the table's and rounding's share).
    """
    s = Scene(p=1.0, grains=1, v_impulse=1e-3, duration=1.0)    # 12 periods
    pl = plan(s)
    rec, lmp, ref = run(pl, tmp_path / "one")
    assert rec.crosscheck["status"] == "passed"
    assert all(f is None for f in rec.exponents.values())   # no depth to fit
    w = math.sqrt(s.eta / s.mass)
    t = lmp.time
    for traj in (lmp, ref):
        v = traj.velocity[:, 0]
        discrete = s.v_impulse * np.cos(verlet_frequency(w, pl.dt) * t)
        assert np.abs(v - discrete).max() <= 1e-9 * s.v_impulse
        phase = (verlet_frequency(w, pl.dt) - w) * t[-1]
        assert np.abs(v - s.v_impulse * np.cos(w * t)).max() <= 1.01 * phase * s.v_impulse


def test_one_grain_bounces_off_the_floor(tmp_path):
    """g = 0, v_i = 1: an elastic collision with the fixed floor. The grain
    leaves at -v_i after t_c = 2 (d_max / v_i) sqrt(pi) Gamma(1 + 1/(p+1)) /
    Gamma(1/2 + 1/(p+1)), d_max = ((p+1) m v_i**2 / (2 eta))**(1/(p+1)) (from
    energy conservation, int_0^1 dx / sqrt(1 - x**(p+1)) as a Beta function).
    Measured: t_c off by 1.3e-5 relative and |v_out| by 1.2e-6, in dt**2
    (halving the step quarters both); bounds (omega dt)**2 / 8 with omega the
    contact's at d_max ((omega dt)**2 = 4.1e-4).
    """
    s = Scene(p=1.5, grains=1, gravity=0.0, v_impulse=1.0, duration=0.2)
    pl = plan(s)
    rec, lmp, ref = run(pl, tmp_path / "bounce")
    assert rec.crosscheck["status"] == "passed"
    p, eta, m, vi = s.p, s.eta, s.mass, s.v_impulse
    d_max = ((p + 1.0) * m * vi ** 2 / (2.0 * eta)) ** (1.0 / (p + 1.0))
    q = 1.0 / (p + 1.0)
    t_c = 2.0 * d_max / vi * math.sqrt(math.pi) * gamma(1.0 + q) / gamma(0.5 + q)
    omega = math.sqrt(float(contact.stiffness(d_max, eta, p)) / m)
    bound = (omega * pl.dt) ** 2 / 8.0
    for traj in (lmp, ref):
        overlap = traj.displacement[:, 0]                # the floor contact; delta0 = 0
        assert overlap[-1] < 0.0 and np.all(np.diff(overlap[overlap < 0]) < 0)   # gone for good
        v_out = traj.velocity[-1, 0]
        assert abs(v_out / vi + 1.0) <= bound
        # in free flight since t_c: overlap = v_out (t - t_c)
        assert traj.time[-1] - overlap[-1] / v_out == pytest.approx(t_c, rel=bound)


def test_two_grains_normal_modes(tmp_path):
    """p = 1, g = 1, weak: grain 1 on grain 2 by a spring k, grain 2 on the floor
    by k. Modes w**2 = (k/m)(3 -+ sqrt 5)/2; from the impulse on grain 1,
    v_n(t) = v_i sum_k e_k1 e_kn cos(w_k t). Verlet keeps the modes (the
    scheme is linear) with each at its discrete frequency w~_k: measured within
    3.8e-11 of v_i (LAMMPS; reference 1.3e-14), allowed 1e-9 as for one grain.
    Against the continuous modes: 7.4e-4 and 1.10e-3 of v_i (grains 1, 2)
    within sum_k |e_k1 e_kn| |w~_k - w_k| T v_i = 7.7e-4 and 1.15e-3.
    """
    s = Scene(p=1.0, grains=2, v_impulse=1e-3, depth=2, duration=1.0)
    pl = plan(s)
    assert list(pl.schedule.probe_grains) == [1, 2]
    rec, lmp, ref = run(pl, tmp_path / "two")
    assert rec.crosscheck["status"] == "passed"
    assert all(f is None for f in rec.exponents.values())
    k_over_m = s.eta / s.mass
    w2 = k_over_m * np.array([(3.0 - math.sqrt(5.0)) / 2.0, (3.0 + math.sqrt(5.0)) / 2.0])
    lam, modes = np.linalg.eigh(k_over_m * np.array([[1.0, -1.0], [-1.0, 2.0]]))
    np.testing.assert_allclose(lam, w2, rtol=1e-12)
    w = np.sqrt(w2)
    wd = verlet_frequency(w, pl.dt)
    t = lmp.time[:, None]
    for traj in (lmp, ref):
        for n in (0, 1):
            weight = modes[0] * modes[n]                # e_k1 e_kn, k over the two modes
            exact = s.v_impulse * (weight * np.cos(w * t)).sum(axis=1)
            discrete = s.v_impulse * (weight * np.cos(wd * t)).sum(axis=1)
            v = traj.velocity[:, n]
            assert np.abs(v - discrete).max() <= 1e-9 * s.v_impulse
            phase = float(np.sum(np.abs(weight) * (wd - w))) * t[-1, 0]
            assert np.abs(v - exact).max() <= 1.01 * phase * s.v_impulse
