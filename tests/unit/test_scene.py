import math

import numpy as np
import pytest

from granchain.errors import InputError
from granchain.model.plan import plan
from granchain.model.scene import Scene
from granchain.model import layout as layouts


def test_static_overlaps_follow_eq4():
    s = Scene(grains=1000)
    pl = plan(s)
    n = np.arange(1, 1001)
    # Eq. 4: m g n = eta delta_n^p, to rounding
    np.testing.assert_allclose(s.eta * pl.statics.overlaps ** s.p, s.mass * s.gravity * n,
                               rtol=1e-13)


def test_deck_geometry_keeps_every_overlap():
    # the compact deck shifts grains, never overlaps: D0' - gap = delta0 to rounding of coordinates
    pl = plan(Scene(grains=3000))
    lay = layouts.layout(pl)
    gaps = np.diff(lay.positions)
    ulp = np.spacing(np.abs(lay.positions).max())
    np.testing.assert_allclose(lay.diameter - gaps, pl.statics.overlaps, rtol=0, atol=2 * ulp)
    assert np.abs(lay.positions).max() < 1024     # coordinates stay small


def test_compact_deck_keeps_non_neighbours_apart():
    pl = plan(Scene(grains=3000, v_impulse=1.0))
    lay = layouts.layout(pl)
    k, d0 = lay.types, lay.diameter
    # nearest pair that the exclusions let interact beyond a contact: k - 1 grains apart
    closest = (k - 1) * (d0 - pl.bounds.max_overlap)
    assert closest > d0 + lay.skin


def test_dynamic_overlap_bound_is_energy_bound():
    s = Scene(grains=100, v_impulse=10.0, gravity=0.0)
    d = plan(s).bounds.dynamic_overlap
    # all the impulse's energy in one contact: eta d^(p+1)/(p+1) = m v^2 / 2
    assert s.eta * d ** (s.p + 1) / (s.p + 1) == pytest.approx(0.5 * s.mass * 100.0, rel=1e-12)


def test_run_ends_before_the_floor_echo():
    pl = plan(Scene(grains=3000))
    sc = pl.schedule
    assert sc.run_time <= sc.echo_time
    assert sc.echo_time == pl.travel.echo_time(sc.measured_depth)
    assert 0.5 * pl.grains < sc.measured_depth < pl.grains


def test_timestep_below_stability_limit():
    pl = plan(Scene())
    assert pl.dt < pl.bounds.stability_limit / 10


def test_probes_cover_fit_range():
    s = Scene()
    sc = plan(s).schedule
    g = sc.probe_grains
    assert g[0] == 1 and g[-1] == sc.measured_depth
    assert np.sum(g >= sc.fit_from) >= s.probes - 1


def test_replace_rechecks():
    with pytest.raises(InputError):
        Scene().replace(p=-1.0)


@pytest.mark.parametrize("field, value, words", [
    ("p", 0.0, "> 0"), ("p", math.nan, "finite"), ("eta", -1.0, "> 0"),
    ("grains", 10.5, "whole"), ("grains", 0, "> 0"), ("gravity", -1.0, ">= 0"),
    ("v_impulse", math.inf, "finite"), ("mass", "heavy", "number"),
    ("engine", "gromacs", "lammps, reference"),
    ("p", 0.5, "1 <= p"), ("p", 1e300, "1 <= p"), ("grains", 10**12, "at most"),
    ("probes", 2, "at least"), ("mass", 1e-320, "magnitude"),
])
def test_bad_fields_are_named(field, value, words):
    with pytest.raises(InputError) as err:
        Scene(**{field: value})
    assert err.value.option == field
    assert words in str(err.value)


@pytest.mark.parametrize("field, value, words", [
    ("timestep", 1.0, "stability limit"), ("v_impulse", 1e6, "validity"),
    ("depth", 10**6, "at most"), ("timestep", 1e-300, "steps"), ("duration", 1e12, "steps"),
])
def test_bad_combinations_are_named_by_the_plan(field, value, words):
    """Checks that involve the other inputs are the plan's: the scene takes the
    field, plan(scene) refuses it, naming it."""
    scene = Scene(**{field: value})
    with pytest.raises(InputError) as err:
        plan(scene)
    assert err.value.option == field
    assert words in str(err.value)
