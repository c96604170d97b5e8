"""The error budget's model against a converged solution: the reference at the
budget's choice meets the tolerance, and the step's error is second order."""

import math

import pytest

from granchain.model import budget
from granchain.model.plan import plan
from granchain.model.scene import Scene

from budget_peaks import peak_error, reference_peaks


@pytest.mark.parametrize("kw", [dict(p=1.5), dict(p=1.2), dict(p=2.0), dict(v_impulse=1e3)])
def test_reference_at_the_budgets_choice_meets_the_tolerance(kw):
    """The reference at the budget's step and cadence, against the converged
    solution, on a short chain. The timestep model is fitted on chains of 1000
    grains and more; here it under-predicts by up to 1.4x (measured 6.9e-5 to
    8.0e-5 against the shares' 6.5e-5), so the bound is the tolerance less a
    tenth, more than LAMMPS's engine error on 300 grains (~1e-6)."""
    scene = Scene(grains=300, **kw)
    dt = plan(scene).dt
    fine = scene.replace(timestep=dt / 8, samples_per_period=256)
    ref = reference_peaks(fine, "yoshida4")
    err = peak_error(reference_peaks(scene), ref)
    assert err <= 0.9 * scene.tolerance, err


def test_timestep_error_is_second_order_as_modelled():
    scene = Scene(grains=300)
    pl = plan(scene)
    fine = scene.replace(timestep=pl.dt / 8, samples_per_period=256)
    ref = reference_peaks(fine, "yoshida4")
    e1 = peak_error(reference_peaks(scene.replace(samples_per_period=256)), ref)
    e2 = peak_error(reference_peaks(scene.replace(timestep=pl.dt / 2, samples_per_period=256)), ref)
    assert math.log2(e1 / e2) == pytest.approx(2.0, abs=0.3)
    predicted = budget.timestep_error(pl.bounds.signal_omega, pl.dt, scene.p)
    # C is fitted on 1000- and 3000-grain chains; a 300-grain chain sits 1.4x above it
    assert predicted / 2 <= e1 <= 1.5 * predicted
