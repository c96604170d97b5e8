import math

import numpy as np
import pytest

from workflow.errors import InputError
from workflow.scene import Scene


def test_static_overlaps_follow_eq4():
    s = Scene(grains=1000)
    n = np.arange(1, 1001)
    # Eq. 4: m g n = eta delta_n^p, to rounding
    np.testing.assert_allclose(s.eta * s.static_overlaps ** s.p, s.mass * s.gravity * n, rtol=1e-13)


def test_deck_geometry_keeps_every_overlap():
    # the compact deck shifts grains, never overlaps: D0' - gap = delta0 to rounding of coordinates
    s = Scene(grains=3000)
    gaps = np.diff(s.static_positions)
    ulp = np.spacing(np.abs(s.static_positions).max())
    np.testing.assert_allclose(s.deck_diameter - gaps, s.static_overlaps, rtol=0, atol=2 * ulp)
    assert np.abs(s.static_positions).max() < 1024     # coordinates stay small


def test_compact_deck_keeps_non_neighbours_apart():
    s = Scene(grains=3000, v_impulse=1.0)
    k, d0 = s.deck_types, s.deck_diameter
    # nearest pair that the exclusions let interact beyond a contact: k - 1 grains apart
    closest = (k - 1) * (d0 - s.max_overlap)
    assert closest > d0 + s.deck_skin


def test_dynamic_overlap_bound_is_energy_bound():
    s = Scene(grains=100, v_impulse=10.0, gravity=0.0)
    d = s.dynamic_overlap
    # all the impulse's energy in one contact: eta d^(p+1)/(p+1) = m v^2 / 2
    assert s.eta * d ** (s.p + 1) / (s.p + 1) == pytest.approx(0.5 * s.mass * 100.0, rel=1e-12)


def test_run_ends_before_the_floor_echo():
    s = Scene(grains=3000)
    assert s.run_time <= s.echo_time(s.measured_depth)
    assert 0.5 * s.grains < s.measured_depth < s.grains


def test_timestep_below_stability_limit():
    s = Scene()
    assert s.dt < s.stability_limit / 10


def test_probes_cover_fit_range():
    s = Scene()
    g = s.probe_grains
    assert g[0] == 1 and g[-1] == s.measured_depth
    assert np.sum(g >= s.fit_from) >= s.probes - 1


def test_replace_rechecks():
    with pytest.raises(InputError):
        Scene().replace(p=-1.0)


@pytest.mark.parametrize("field, value, words", [
    ("p", 0.0, "> 0"), ("p", math.nan, "finite"), ("eta", -1.0, "> 0"),
    ("grains", 10.5, "whole"), ("grains", 0, "> 0"), ("gravity", -1.0, ">= 0"),
    ("v_impulse", math.inf, "finite"), ("mass", "heavy", "number"),
    ("engine", "gromacs", "lammps, reference"), ("timestep", 1.0, "stability limit"),
    ("v_impulse", 1e6, "validity"), ("depth", 10**6, "at most"),
    ("p", 0.5, "1 <= p"), ("p", 1e300, "1 <= p"), ("grains", 10**12, "at most"),
    ("probes", 2, "at least"), ("mass", 1e-320, "magnitude"), ("timestep", 1e-300, "steps"),
    ("duration", 1e12, "steps"),
])
def test_bad_fields_are_named(field, value, words):
    with pytest.raises(InputError) as err:
        Scene(**{field: value})
    assert err.value.option == field
    assert words in str(err.value)
