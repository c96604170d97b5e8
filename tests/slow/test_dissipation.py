"""Damped chains at full length in the reference: the error budget holds with
the damping's first-order term, a damped horizontal chain's pulse decays with
depth and converges in the step at first order, and the paper's vertical
chain with a small dissipation time changes its exponents by what is stated
in docs/dissipation.md."""

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.analysis import fits, observables
from granchain.engines.reference import driver


def peaks(scene):
    pl = plan(scene)
    traj = driver.run(pl, window=True).trajectory
    return pl, observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement,
                                          pl.statics.velocity)


@pytest.mark.parametrize("damping", [
    dict(dissipation_time=2e-3, v_impulse=1e-2, gravity=0.0),
    dict(dissipation_time=2e-3, v_impulse=1e-3, gravity=1.0),
    dict(restitution=0.9, v_impulse=1e-2, gravity=0.0),
    dict(restitution=0.9, v_impulse=1e-3, gravity=1.0),
])
def test_the_budget_holds_with_damping(damping):
    # against a run at a quarter of the step, extrapolated (the error is first order:
    # the coarse run's is 4/3 of the difference): the peaks at every probe the
    # signal reaches within the tolerance 1e-4 (measured 6.2e-5, 3.5e-5, 4.9e-5 and
    # 5.1e-5 against a run at an eighth of the step; the step's share is 5.5e-5)
    scene = Scene(engine="reference", grains=400, depth=200, **damping)
    pl, coarse = peaks(scene)
    _, fine = peaks(scene.replace(timestep=pl.dt / 4, duration=pl.steps * pl.dt))
    rel = np.abs(coarse.v_peak / fine.v_peak - 1.0) * 4.0 / 3.0
    reached = np.isfinite(rel)
    assert reached.sum() >= 15
    assert rel[reached].max() < scene.tolerance
    assert pl.budget.predicted["timestep"] <= 0.55 * scene.tolerance * (1 + 1e-12)


def test_a_damped_horizontal_chain_decays_and_converges_at_first_order():
    # the leading pulse loses amplitude bead by bead (at grain 176: 0.11 of the
    # impulse, against 0.68 undamped); halving the step halves the change of the
    # deepest peak (ratios 2.05 to 2.11 measured): first order, as the half-step
    # velocity in the damping makes it
    base = Scene(engine="reference", grains=400, depth=200, gravity=0.0, v_impulse=1e-2,
                 dissipation_time=2e-3)
    pl, pk = peaks(base)
    reached = np.isfinite(pk.v_peak)
    v = pk.v_peak[reached]
    assert np.all(np.diff(v[3:]) < 0) and v[-1] < 0.3 * v[3]
    k = np.nonzero(reached)[0][-1]
    elastic = plan(base.replace(dissipation_time=None))
    values = [peaks(base.replace(timestep=elastic.dt * f, duration=pl.steps * pl.dt))[1].v_peak[k]
              for f in (1.0, 0.5, 0.25, 0.125)]
    steps = np.abs(np.diff(values))
    ratios = steps[:-1] / steps[1:]
    assert np.all((ratios > 1.8) & (ratios < 2.3)), ratios


def test_a_small_dissipation_time_steepens_the_papers_exponents():
    # the paper's chain (p = 3/2, 3000 grains, v_i = 1e-3) with A = 1e-4: the
    # velocity exponent goes from -0.2500 to -0.2884, the displacement's from
    # -0.0892 to -0.1098; the speed's stays (0.1676 and 0.1675)
    out = {}
    for a in (None, 1e-4):
        scene = Scene(engine="reference", grains=3000, v_impulse=1e-3, dissipation_time=a)
        pl, pk = peaks(scene)
        out[a] = fits.fit_peaks(pk, pl)
    v0, v1 = out[None]["velocity"]["exponent"], out[1e-4]["velocity"]["exponent"]
    assert v0 == pytest.approx(-0.2500, abs=1e-3)
    assert v1 - v0 == pytest.approx(-0.0384, abs=3e-3)
    a0, a1 = out[None]["displacement"]["exponent"], out[1e-4]["displacement"]["exponent"]
    assert a1 - a0 == pytest.approx(-0.0206, abs=3e-3)
    assert out[1e-4]["speed"]["exponent"] == pytest.approx(out[None]["speed"]["exponent"], abs=1e-3)
