"""Properties over generated scenes (hypothesis), without LAMMPS: the
reference's equilibrium is balanced to rounding, the momentum identity
covers gaps and the floor, and a deck read back reproduces its scene."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, note, settings

from granchain.engines import reference
from granchain.engines.lammps import data, deck, names, readback, style
from granchain.engines.lammps.text import fmt
from granchain.model import contact
from granchain.model import layout as layouts
from granchain.model.plan import Plan, plan
from granchain.model.scene import Scene

from generated import EPS, scenes
from momentum_run import momentum_run, momentum_steps, with_step


COMMITTED = [("weak", 1e-3), ("intermediate", 1.0), ("strong", 1e3)]




def data_z(files: dict) -> np.ndarray:
    """z of atoms 1..N+1 as the data file holds them."""
    lines = files[names.DATA].splitlines()
    rows = lines[lines.index("Atoms # atomic") + 2:]
    return np.array([float(line.split()[4]) for line in rows])


def balance_ulps(pl: Plan) -> np.ndarray:
    """L_n = max |ln x| of the balance's two contacts (n, n - 1), x = m g n / eta."""
    scene = pl.scene
    if scene.gravity == 0.0:
        return np.zeros(pl.grains)
    n = np.arange(1, pl.grains + 1)
    ln_x = np.abs(np.log(scene.mass * scene.gravity * n / scene.eta))
    return np.maximum(ln_x, np.concatenate([[0.0], ln_x[:-1]]))


def upward_force(delta: np.ndarray, scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """Net upward force on each grain in absolute form, F(delta_n) - F(delta_{n-1})
    - m g (delta_0 = 0: nothing above grain 1), and the largest of its terms."""
    f = contact.force(delta, scene.eta, scene.p)
    above = np.concatenate([[0.0], f[:-1]])
    weight = scene.mass * scene.gravity
    return f - above - weight, np.maximum(np.maximum(f, above), weight)


def assert_reproduces(back: dict, pl: Plan):
    scene, lay = pl.scene, layouts.layout(pl)
    # integers, strings and doubles the deck writes with 17 digits (round-trip exact)
    assert back["grains"] == pl.grains and back["atoms"] == pl.grains + 1
    assert back["deck_types"] == lay.types
    assert back["mass"] == scene.mass and back["v_impulse"] == scene.v_impulse
    assert back["timestep"] == pl.dt and back["steps"] == pl.steps
    assert back["deck_diameter"] == lay.diameter and back["diameter"] == scene.diameter
    assert back["skin"] == lay.skin and back["top_grains"] == [1]
    assert np.array_equal(back["probe_grains"], pl.schedule.probe_grains)
    assert back["sample_every"] == pl.budget.sample_every and back["pair"] == scene.pair
    if scene.pair == "table":
        assert back["table_style"] == scene.table_style
        assert back["table_length"] == back["table_knots"] == lay.table_length
        assert back["table_spacing"] == scene.table_spacing
    # the deck writes the weight m g; over m it is g but for two roundings (U
    # each, relative), at most 2 ulps of g
    assert abs(back["gravity"] - scene.gravity) <= 2 * math.ulp(scene.gravity)
    # p and eta from two knots, F_i = eta d_i**p each within 1.5 ulps (pow, product):
    # p = ln(F_1/F_2) / ln(d_1/d_2) is off by ~4 ulps / ln(d_1/d_2) (>= ln 99, the
    # shortest table) plus its own roundings, a few ulps of p; eta = F_1 / d_1**p
    # by that error times |ln d_1| (< 25 over the drawn magnitudes) plus 2.5 ulps:
    # below 1e-13 relative. Lepton: p = fl(p + 1) - 1 and eta = fl(eta / (p + 1))
    # fl(p + 1), a few ulps. 1e-12 is the same order with margin.
    assert back["p"] == pytest.approx(scene.p, rel=1e-12, abs=0)
    assert back["eta"] == pytest.approx(scene.eta, rel=1e-12, abs=0)
    # static overlaps: the data file's coordinates are the cumulative sum of
    # rounded gaps D0' - delta0, shifted to centre the chain; the gap, the sum,
    # the shift of z_n and z_{n+1}, their difference and the subtraction from D0'
    # each round by half an ulp of at most the chain's extent: 3 ulps
    extent = max(float(np.max(np.abs(np.cumsum(lay.diameter - pl.statics.overlaps)))),
                 lay.diameter)
    overlaps = back["static_overlaps"]
    assert overlaps.shape == pl.statics.overlaps.shape
    assert np.all(np.abs(overlaps - pl.statics.overlaps) <= 3 * math.ulp(extent))


@settings(max_examples=100)
@given(pl=scenes())
@example(pl=plan(Scene(grains=300, p=1.5, eta=5657e2, mass=1e-2, gravity=0.1, v_impulse=0.0)))
@example(pl=plan(Scene(grains=300, p=3.5, compact_deck=False, diameter=1e4)))
@example(pl=plan(Scene(grains=50, p=2.0, gravity=0.0, v_impulse=1.0)))
@example(pl=plan(Scene(grains=100, p=1.0, mass=1e2, gravity=10.0, eta=56.57, diameter=1e4,
                       v_impulse=0.0)))
def test_reference_equilibrium_is_balanced_to_rounding(pl):
    scene, lay = pl.scene, layouts.layout(pl)
    n = pl.grains
    accel = reference.acceleration_function(pl)
    # at psi = 0 every contact's excess force is F(delta0) - F(delta0) of the same
    # arithmetic: zero to the last bit, in one chain and in a batch of them
    assert np.all(accel(np.zeros(n), np.empty(n)) == 0.0)
    assert np.all(accel(np.zeros((3, n)), np.empty((3, n))) == 0.0)
    L = balance_ulps(pl)
    p = scene.p

    # Eq. 4 in absolute form at the scene's static overlaps
    net, largest = upward_force(pl.statics.overlaps, scene)
    assert np.all(np.abs(net) <= (7 + 2 * p + L) * EPS * largest)

    # the deck's start: the data file's coordinates are the equilibrium rounded to
    # doubles, which leaves each grain a net force far beyond the ulps of its terms
    # (1e5 ulps on the default compact deck, up to 1e-4 of a grain's weight on the
    # generated full-diameter ones); the reference, started at
    # initial_displacement, must see that same force, to the bound above
    z = data_z({names.DATA: data.data_text(pl, lay)})
    assert np.array_equal(z, lay.positions)
    net, largest = upward_force(lay.diameter - np.diff(z), scene)
    psi0 = reference.initial_displacement(pl)
    pushed = -scene.mass * accel(psi0, np.empty(n))    # a is downward (+z): -m a is upward
    gap = np.abs(net - pushed)
    note(f"worst {np.max(gap / (EPS * np.maximum(largest, 1e-300))):.3g} ulps")
    assert np.all(gap <= (14 + 4 * p + L) * EPS * largest)


@pytest.mark.parametrize("grains, gravity, v_impulse", [(30, 0.0, 10.0), (60, 1.0, 1e3)])
def test_momentum_identity_covers_gaps_and_the_floor(grains, gravity, v_impulse):
    """Strong impulses open the top contact and the floor throws the chain back
    up: the identity holds where the impulses reverse the momentum."""
    pl = with_step(plan(Scene(grains=grains, gravity=gravity, v_impulse=v_impulse)), 0.5)
    run = momentum_run(pl, [v_impulse], momentum_steps(pl), batched=False)
    assert run["opened"] and run["worst"][0] <= 1.0
    assert run["momentum"][0] < 0                  # the floor has thrown the chain back up


@settings(max_examples=80)
@given(pl=scenes(pairs=("table", "lepton")))
@example(pl=plan(Scene(grains=1, p=1.0, gravity=0.0, v_impulse=1e-6, table_spacing="r")))
@example(pl=plan(Scene(grains=300, p=3.5, table_style="linear", compact_deck=False)))
@example(pl=plan(Scene(grains=120, p=2.0, gravity=5.0, pair="lepton")))
def test_deck_read_back_reproduces_the_scene(pl):
    assert_reproduces(readback.read_back(deck.build(pl)), pl)


@pytest.mark.parametrize("name, v_impulse", COMMITTED)
def test_committed_decks_read_back_as_their_scenes(name, v_impulse):
    folder = Path(__file__).resolve().parents[2] / "lammps_inputs" / name
    files = {f.name: f.read_text() for f in folder.iterdir() if not f.name.startswith(".")}
    assert_reproduces(readback.read_back(files), plan(Scene(v_impulse=v_impulse)))


def test_read_back_reads_commands_not_comments():
    pl = plan(Scene(grains=50))
    files = deck.build(pl)
    text = files[names.INPUT]
    # the header comment states p, eta, m, g, N and v_i as well; read_back must not use it
    header = next(line for line in text.splitlines() if line.startswith("# p = "))
    garbled = header.replace("p = 1.5", "p = 2.5").replace("eta = 5657.0", "eta = 1.0")
    garbled = garbled.replace("N = 50", "N = 7").replace("g = 1.0", "g = 3.0")
    assert all(x in garbled for x in ("p = 2.5", "eta = 1.0", "N = 7", "g = 3.0"))
    back = readback.read_back({**files, names.INPUT: text.replace(header, garbled)})
    assert_reproduces(back, pl)
    # the commands are what counts
    faster = text.replace(f"velocity        top set 0.0 0.0 {fmt(pl.scene.v_impulse)}",
                          "velocity        top set 0.0 0.0 0.5")
    assert readback.read_back({**files, names.INPUT: faster})["v_impulse"] == 0.5
    with pytest.raises(ValueError, match="no header comment"):
        readback.read_back({**files, names.INPUT: text.replace(header, "#")})


def test_read_back_of_a_generous_table_deck():
    """The benchmark's generous table (linear, even in r, from 0.1 D0') reads
    back too; fewer knots than its 1e6 keep the test fast."""
    pl = plan(Scene(grains=40, compact_deck=False, p=2.0))
    back = readback.read_back(deck.build(pl, style.Style(generous_table=True,
                                                         generous_points=3000)))
    assert (back["table_style"], back["table_spacing"]) == ("linear", "r")
    assert back["table_length"] == back["table_knots"] == 3000
    assert back["p"] == pytest.approx(pl.scene.p, rel=1e-12, abs=0)
    assert back["eta"] == pytest.approx(pl.scene.eta, rel=1e-12, abs=0)
