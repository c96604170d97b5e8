"""The wound deck (model.layout._wind): a dissipative chain whose contacts stay
closed runs in lanes of a periodic triclinic box, with coordinates a lane long
instead of a chain long, and the same overlaps as the straight deck."""

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.engines.lammps.data import data_text
from granchain.model import precision
from granchain.model.layout import LANE_LENGTH, layout


def damped(grains=3000, **kw):
    return plan(Scene(grains=grains, v_impulse=1e-3, restitution=0.9, **kw))


@pytest.mark.parametrize("grains", [300, 3000])
def test_the_wound_chain_has_the_straight_chains_overlaps(grains):
    pl = damped(grains)
    wound, straight = layout(pl), layout(pl, wind=False)
    assert wound.wound and not straight.wound
    lanes = np.asarray(wound.lanes)
    assert lanes[0] == 0 and set(np.diff(lanes)) <= {0, 1}          # lane after lane, down the chain
    reach = wound.diameter + wound.skin
    assert wound.period >= LANE_LENGTH * reach and wound.lane_width > reach
    assert np.all(np.abs(wound.positions) < 0.5 * wound.period)
    assert wound.positions[0] == pytest.approx(-0.5 * wound.period + reach)   # room above the top
    # the overlaps LAMMPS sees at t = 0: the straight deck's and the statics', to the
    # rounding of each deck's coordinates (a lane's length, the chain's extent)
    exact = pl.statics.overlaps
    ulp_wound = np.spacing(wound.period)
    ulp_straight = np.spacing(straight.largest_coordinate)
    assert np.max(np.abs(wound.start_overlaps - exact)) <= 2 * ulp_wound
    assert np.max(np.abs(straight.start_overlaps - exact)) <= 2 * ulp_straight
    assert ulp_straight / ulp_wound >= (16 if grains == 3000 else 4)
    # LAMMPS's rounding, and the floor the cross-check allows for it, shrink with them
    assert precision.rms_ulp(wound.positions) < precision.rms_ulp(straight.positions) / 4
    if grains == 3000:
        assert precision.rounding_floor(pl, wound) < precision.rounding_floor(pl, straight) / 16


def test_the_data_file_puts_each_lane_inside_the_tilted_box():
    pl = damped(1000)
    lay = layout(pl)
    text = data_text(pl, lay).splitlines()
    xlo, xhi = map(float, next(l for l in text if l.endswith("xlo xhi")).split()[:2])
    zlo, zhi = map(float, next(l for l in text if l.endswith("zlo zhi")).split()[:2])
    xy, xz, yz = map(float, next(l for l in text if l.endswith("xy xz yz")).split()[:3])
    assert (xy, yz) == (0.0, 0.0) and xz == -lay.lane_width and zhi - zlo == lay.period
    atoms = [l.split() for l in text[text.index("Atoms # sphere") + 2:]]
    x = np.array([float(a[4]) for a in atoms])
    z = np.array([float(a[6]) for a in atoms])
    assert np.array_equal(x, np.asarray(lay.lanes) * lay.lane_width)
    assert np.array_equal(z, lay.positions)
    sheared = x - xz * (z - zlo) / (zhi - zlo)             # x in the box's own frame
    assert np.all((sheared > xlo) & (sheared < xhi)) and np.all((z >= zlo) & (z < zhi))
    assert abs(xz) <= 0.5 * (xhi - xlo)                   # LAMMPS's limit on a tilt


@pytest.mark.parametrize("scene", [
    Scene(grains=3000, v_impulse=1e-3),                               # elastic: the table deck
    Scene(grains=300, v_impulse=1e-3, restitution=0.9, gravity=0.0),  # contacts open
    Scene(grains=3000, v_impulse=1e-3, restitution=0.9, compact_deck=False),
    Scene(grains=20, v_impulse=1e-3, restitution=0.9),                # one lane would hold it
])
def test_other_chains_stay_straight(scene):
    assert not layout(plan(scene)).wound
