"""Properties over generated scenes (hypothesis), without LAMMPS: the
reference's equilibrium is balanced to rounding, the momentum identity
covers gaps and the floor, and a deck read back reproduces its scene."""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, event, example, given, note, settings
from hypothesis import strategies as st

from granchain.engines import reference
from granchain.engines.lammps import data, deck, names, readback, style
from granchain.engines.lammps.text import fmt
from granchain.errors import InputError
from granchain.model import contact
from granchain.model import layout as layouts
from granchain.model.plan import Plan, plan
from granchain.model.scene import TABLE_SPACINGS, TABLE_STYLES, Scene

EPS = float(np.finfo(float).eps)


U = EPS / 2


FIELDS = {f.name for f in dataclasses.fields(Scene)}


# A scene whose table is longer than this gets table_points (drawn up to it)
# instead: its own length can reach 2e6 rows, seconds to write and to read, and
# the length changes none of the properties below.
TABLE_CAP = 20_000


COMMITTED = [("weak", 1e-3), ("intermediate", 1.0), ("strong", 1e3)]


# Hypothesis leans towards simple values: a bare float in [0, 1] is below 1e-4
# in a quarter of the draws, the first branch of one_of is taken in half. So a
# value is placed in one of CELLS even cells of its range drawn with sampled_from
# (even odds), and by a float within that cell; choices are sampled_from too.
CELLS = 64


def spread(to_value):
    """to_value(t) for t spread evenly over [0, 1] (shrinking towards t = 0)."""
    return st.builds(lambda k, f: to_value((k + f) / CELLS),
                     st.sampled_from(range(CELLS)), st.floats(0.0, 1.0))


def uniform(lo: float, hi: float):
    return spread(lambda t: min(hi, lo + (hi - lo) * t))


def log_uniform(lo: float, hi: float):
    return spread(lambda t: min(hi, lo * (hi / lo) ** t))


def accept(inputs: dict) -> Plan:
    """The scene's plan, or a skipped example if the model refuses it (the scene,
    its plan or the deck's layout); a refusal must name one of the scene's
    inputs, first thing in its message."""
    try:
        pl = plan(Scene(**inputs))
        layouts.layout(pl)
        return pl
    except InputError as exc:
        assert exc.option in FIELDS, exc
        assert str(exc).startswith(f"{exc.option}: "), exc
        event(f"refused: {exc.option}")
        assume(False)


@st.composite
def scenes(draw, pairs=("table",), max_grains=300):
    """Plans of generated scenes (the ones the model accepts)."""
    # a quarter of the chains horizontal, a sixth of the impulses 0 (where there
    # is gravity), a third of the exponents one the reference special-cases
    gravity = draw(st.sampled_from([0.0, None, None, None]))
    if gravity is None:
        gravity = draw(log_uniform(0.1, 10.0))
    impulse = draw(st.sampled_from([0.0 if gravity > 0 else None] + [None] * 5))
    p = draw(st.sampled_from([1.0, 1.5, 2.0, None, None, None]))
    inputs = dict(
        p=draw(uniform(1.0, 3.5)) if p is None else p,
        v_impulse=draw(log_uniform(1e-6, 1e3)) if impulse is None else impulse,
        grains=draw(st.integers(1, max_grains)),
        gravity=gravity,
        eta=draw(log_uniform(5657e-2, 5657e2)),
        mass=draw(log_uniform(1e-2, 1e2)),
        diameter=draw(log_uniform(1.0, 1e4)),
        compact_deck=draw(st.booleans()),
        table_style=draw(st.sampled_from(TABLE_STYLES)),
        table_spacing=draw(st.sampled_from(TABLE_SPACINGS)),
        pair=draw(st.sampled_from(pairs)),
    )
    pl = accept(inputs)
    if pl.scene.pair == "table" and layouts.layout(pl).table_length > TABLE_CAP:
        pl = accept(dict(inputs, table_points=draw(st.integers(1000, TABLE_CAP))))
    return pl


def replace(pl: Plan, **changes) -> Plan:
    """The plan of the scene with some inputs changed."""
    return accept(dict(pl.scene.inputs(), **changes))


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


def floor_force(excess, psi: np.ndarray) -> np.ndarray:
    """G = -e_N, on chains of the shape accel sees, by the same operations."""
    dpsi = np.empty_like(psi)
    np.subtract(psi[..., :-1], psi[..., 1:], out=dpsi[..., :-1])
    dpsi[..., -1] = psi[..., -1]
    return -excess(dpsi, np.empty_like(psi))[..., -1].copy()


def momentum_run(pl: Plan, impulses, steps: int, batched: bool):
    """Integrate chains (one per impulse; ``batched``: as rows of one (B, N)
    array, else one (N,) chain) and compare sum(m v) with the impulses at every
    step. Returns, per chain, the largest |P - predicted| / bound, the momentum
    at stake (|m v_i| + sum of |impulses|), the last bound and momentum, and
    whether the top contact opened (in any chain)."""
    scene = pl.scene
    rows = [pl if v == scene.v_impulse else replace(pl, v_impulse=v) for v in impulses]
    accel = reference.acceleration_function(pl)
    excess = reference.contact_excess(pl.statics.overlaps, scene.eta, scene.p)
    m, dt, n = scene.mass, pl.dt, pl.grains
    h = 0.5 * dt
    psi = np.array([reference.initial_displacement(r) for r in rows])
    v = np.zeros_like(psi)
    v[:, 0] = impulses
    if not batched:
        (psi,), (v,) = psi, v
    a = accel(psi, np.empty_like(psi))
    g = floor_force(excess, psi)
    predicted = m * v[..., 0]                   # every other grain starts at rest
    stake = np.abs(predicted)
    slack = np.zeros_like(predicted)
    worst = np.zeros_like(predicted)
    opened = False
    for _ in range(steps):
        slack += m * np.sum(np.abs(v + h * a) + 4 * np.abs(h * a), axis=-1)
        reference.step_verlet(psi, v, a, accel, dt)
        slack += m * np.sum(np.abs(v) + 4 * np.abs(h * a), axis=-1)
        g1 = floor_force(excess, psi)
        impulse = h * (g + g1)
        predicted = predicted + impulse
        slack += 2 * h * (np.abs(g) + np.abs(g1)) + np.abs(predicted)
        stake += np.abs(impulse)
        g = g1
        momentum = m * np.sum(v, axis=-1)
        bound = U * (slack + m * (n - 1) * np.sum(np.abs(v), axis=-1) + np.abs(momentum))
        off = np.abs(momentum - predicted)
        with np.errstate(divide="ignore", invalid="ignore"):   # a chain at rest: 0 within 0
            worst = np.maximum(worst, np.where(off == 0, 0.0, off / bound))
        if n > 1:
            opened |= bool(np.any(pl.statics.overlaps[0] + psi[..., 0] - psi[..., 1] < 0))
    one = np.atleast_1d
    return dict(worst=one(worst), stake=one(stake), bound=one(bound), momentum=one(momentum),
                opened=opened)


def momentum_steps(pl: Plan, cap: int = 1200) -> int:
    """Long enough for the signal to reach the floor and come back, within the cap."""
    return int(min(cap, max(20, math.ceil(2.2 * pl.travel.travel_time(pl.grains) / pl.dt))))


def with_step(pl: Plan, fraction: float) -> Plan:
    """The plan with a step of ``fraction`` of its stability limit."""
    return replace(pl, timestep=fraction * pl.bounds.stability_limit)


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
