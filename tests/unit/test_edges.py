"""Edge cases of the model, without LAMMPS: an open contact carries no force,
the linear chain's closed form holds for the reference, and impulses beyond
the model's validity are refused."""

import numpy as np
import pytest

from granchain.engines import reference
from granchain.engines.lammps import names, script, table, text
from granchain.errors import InputError
from granchain.model import contact
from granchain.model import layout as layouts
from granchain.model.plan import MAX_OVERLAP_FRACTION, plan
from granchain.model.scene import Scene

from closed_forms import LINEAR, linear_closed_form, rel_diff, verlet_phase_bound


def test_open_contact_carries_no_force():
    s = Scene(p=1.5, grains=100, v_impulse=10.0)
    pl = plan(s)
    lay = layouts.layout(pl)
    assert np.all(contact.force([-1.0, -1e-12, 0.0], s.eta, s.p) == 0.0)
    assert np.all(contact.energy([-1.0, 0.0], s.eta, s.p) == 0.0)
    # the deck: the pair is cut off at contact, where the table's force and energy are zero
    d0 = lay.diameter
    r, e, f = table.table_rows(pl, lay)
    assert r[-1] == d0 and f[-1] == 0.0 and e[-1] == 0.0 and np.all(f[:-1] > 0.0)
    pair = [line.split() for line in script.input_text(pl, lay).splitlines()
            if line.startswith("pair_coeff")]
    assert pair == [["pair_coeff", "*", "*", names.TABLE, names.TABLE_KEYWORD, text.fmt(d0)]]
    # the reference: with the top contact stretched open, grain 1 feels its weight alone
    psi = np.zeros(pl.grains)
    psi[1:] = pl.statics.overlaps[0] + 0.1
    a = reference.acceleration_function(pl)(psi, np.empty_like(psi))
    assert a[0] == pytest.approx(s.gravity, rel=1e-12)   # F(delta0_1) = m g, to rounding


def test_linear_closed_form_holds_for_the_reference():
    """The closed form is exact: the reference's distance from it is Verlet's
    and shrinks as dt**2 (1.54e-3, then 3.84e-4 at dt/2)."""
    s = Scene(**LINEAR)
    pl = plan(s)
    assert pl.bounds.dynamic_overlap < pl.statics.overlaps[0]           # no contact opens
    errors = []
    for p in (pl, plan(s.replace(timestep=0.5 * pl.dt))):
        traj = reference.run(p).trajectory
        err = rel_diff(traj.velocity, linear_closed_form(p.scene, traj.time, traj.grain)).max()
        assert err <= verlet_phase_bound(p)
        errors.append(err)
    # halving the step quarters the error: nothing but the scheme's dt**2 is left (higher
    # orders are (w dt)**2 ~ 2e-4 of it; 4 +- 0.1 leaves room for where the maximum falls)
    assert errors[0] / errors[1] == pytest.approx(4.0, abs=0.1)


def test_overlaps_beyond_half_a_diameter_are_refused():
    scene = Scene(v_impulse=1e4)                  # the scene takes it; the plan refuses it
    with pytest.raises(InputError) as err:
        plan(scene)                               # p = 3/2: overlaps would reach 58 of 100
    assert err.value.option == "v_impulse"
    assert "validity" in str(err.value) and "half the diameter" in str(err.value)
    assert f"{MAX_OVERLAP_FRACTION * 100:g}" in str(err.value)
    # the limit is the overlap against the grain's size, not the impulse as such
    assert plan(Scene(v_impulse=8e3)).bounds.max_overlap < MAX_OVERLAP_FRACTION * 100.0
    assert (plan(Scene(v_impulse=1e4, diameter=200.0)).bounds.max_overlap
            < MAX_OVERLAP_FRACTION * 200.0)


def test_cli_refuses_beyond_validity_and_writes_nothing(tmp_path, granchain_cli):
    out = tmp_path / "X"
    res = granchain_cli("run", "--v-impulse", "1e4", "--out", out)
    assert res.returncode == 2 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--v-impulse" in lines[0] and "validity" in lines[0]
    assert list(tmp_path.iterdir()) == []
