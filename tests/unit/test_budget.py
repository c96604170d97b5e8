"""The error budget: the choice it makes, and that its error model holds.

The model's claims are checked against a converged solution (the fourth-order
scheme at an eighth of the step, sampled finely) on small chains, where the
reference integrator alone takes a second."""

import pytest

from granchain.model import budget
from granchain.model import layout as layouts
from granchain.model.plan import plan
from granchain.model.scene import Scene

from budget_peaks import peak_error, reference_peaks


def _table_length(scene):
    return layouts.layout(plan(scene)).table_length


def test_shares_add_up_and_the_default_scene_is_within_budget():
    assert sum(budget.SHARES.values()) == pytest.approx(1.0)
    pl = plan(Scene())
    b = pl.budget.record(layouts.layout(pl).table_length, pl.bounds.signal_omega)
    assert b["tolerance"] == budget.TOLERANCE == 1e-4
    assert b["predicted"]["total"] <= b["tolerance"] * (1 + 1e-12)
    assert b["predicted"]["engine_allowance"] == pl.budget.crosscheck_tolerance
    assert b["predicted"] == pl.budget.predicted


def test_tighter_budget_costs_more_in_every_knob():
    loose, tight = plan(Scene(tolerance=1e-3)), plan(Scene(tolerance=1e-5))
    assert tight.dt < loose.dt and tight.steps > loose.steps
    assert tight.budget.samples_per_period > loose.budget.samples_per_period
    assert _table_length(Scene(tolerance=1e-5)) > _table_length(Scene())
    # dt ~ sqrt(tolerance) while below the stability cap
    a, b = plan(Scene(tolerance=1e-5)), plan(Scene(tolerance=4e-5))
    assert b.dt / a.dt == pytest.approx(2.0, rel=1e-12)


def test_sampling_error_model_bounds_the_quartic_refinement():
    scene = Scene(grains=300)
    fine = scene.replace(samples_per_period=256)
    ref = reference_peaks(fine)
    for s in (16, 32):
        err = peak_error(reference_peaks(scene.replace(samples_per_period=s)), ref)
        assert err <= budget.sampling_error(s), (s, err)


def test_chain_from_depth_is_the_shortest_that_keeps_the_echo_out():
    pl = plan(Scene(grains=None, depth=800))
    assert pl.schedule.auto_depth >= 800
    assert plan(Scene(grains=pl.grains - 1)).schedule.auto_depth < 800
    assert plan(Scene(grains=None, depth=800, v_impulse=1e3)).grains != pl.grains
