"""Run-time guards on the reference: each cause is named, the excess energy is
the impulse's, a stable run stays within the guard and one that blows up
stops."""

import math

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.engines import guard, reference
from granchain.errors import StabilityError
from granchain.model import energy
from granchain.model import plan as plan_module


def _start(pl):
    psi, v = reference.initial_state([pl])
    return psi[0], v[0]


@pytest.fixture
def unchecked_step(monkeypatch):
    """Lets a scene take a step beyond its stability limit, as a run that blows up needs:
    the planner's refusal is lifted, every other part of the plan is made as usual."""
    monkeypatch.setattr(plan_module, "STEP_LIMIT", math.inf)
    return float


def test_each_cause_is_named():
    pl = plan(Scene(grains=50, v_impulse=1e-2))
    psi, v = _start(pl)
    g = guard.Guard(pl, psi, v)
    assert g.check(psi, v) is None
    bad = psi.copy()
    bad[10] = np.nan
    assert "no longer finite" in g.check(bad, v)
    squeezed = psi.copy()
    squeezed[:25] += 1.2 * pl.bounds.max_overlap   # contact 25 pressed past the table's range
    assert "beyond the contact table" in g.check(squeezed, v)
    hot = v.copy()
    hot[0] *= 1.2                              # energy up by 44 % of the impulse's
    assert "total energy moved by 0.44" in g.check(psi, hot)


def test_the_excess_energy_is_the_impulse_energy_at_the_start():
    # the deck's rounded equilibrium stores ~ulp-sized overlaps errors: B ~ k ulp**2, nothing
    pl = plan(Scene(grains=300, v_impulse=1e-3))
    psi, v = _start(pl)
    assert energy.excess_energy(pl, psi, v) == pytest.approx(energy.impulse_energy(pl),
                                                             rel=1e-12)


def test_the_reference_conserves_energy_within_the_guard():
    pl = plan(Scene(grains=200, v_impulse=1e-2))
    res = reference.run(pl)
    # Verlet's energy error is ~(omega dt)**2 of the signal's energy; at the budget's step
    # (omega dt ~ 0.01) that is ~1e-5, four orders inside the threshold
    assert 0 < res.energy_error < 1e-4 < guard.ENERGY_THRESHOLD


def test_the_reference_stops_when_it_blows_up(unchecked_step):
    s = Scene(grains=100, v_impulse=1e-2, engine="reference")
    pl = plan(s)
    limit = 2.0 / pl.bounds.omega_max
    bad = plan(s.replace(timestep=unchecked_step(3.0 * limit)))
    assert bad.dt == 3.0 * limit > bad.bounds.stability_limit
    with pytest.raises(StabilityError) as err:
        reference.run(bad)
    assert err.value.engine == "reference" and err.value.step <= bad.steps
    assert err.value.suggested_timestep <= pl.budget.auto_timestep
    assert "try timestep=" in str(err.value)
