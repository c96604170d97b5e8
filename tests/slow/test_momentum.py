"""Momentum changes exactly by the external impulses, over generated scenes
(hypothesis)."""

import dataclasses
import math

import numpy as np
from hypothesis import assume, event, example, given, note, settings
from hypothesis import strategies as st

from granchain.engines import reference
from granchain.errors import InputError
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


@settings(max_examples=40)
@given(pl=scenes(), fraction=st.floats(0.05, 0.9))
@example(pl=plan(Scene(grains=30, gravity=0.0, v_impulse=10.0)), fraction=0.5)
@example(pl=plan(Scene(grains=60, v_impulse=1e3)), fraction=0.8)
@example(pl=plan(Scene(grains=1, p=1.0, gravity=0.0, v_impulse=1.0)), fraction=0.3)
@example(pl=plan(Scene(grains=100, p=2.0, gravity=0.3, v_impulse=1.0)), fraction=0.9)
def test_momentum_changes_exactly_by_the_external_impulses(pl, fraction):
    pl = with_step(pl, fraction)   # any stable step: the identity holds whatever the step
    scene = pl.scene
    steps = momentum_steps(pl)
    single = momentum_run(pl, [scene.v_impulse], steps, batched=False)
    impulses = sorted({scene.v_impulse, 0.1 * scene.v_impulse, 1e-3 * scene.v_impulse}
                      | ({0.0} if scene.gravity > 0 else set()), reverse=True)
    batch = momentum_run(pl, impulses, steps, batched=True)
    for run, v in ((single, [scene.v_impulse]), (batch, impulses)):
        moving = np.array(v) > 0            # a chain at rest moves by its rounding alone
        note(f"{steps} steps, |P - predicted| / bound {np.max(run['worst']):.3g}, "
             f"bound / stake {np.max(run['bound'][..., moving] / run['stake'][..., moving], initial=0):.3g}")
        assert np.all(run["worst"] <= 1.0)
        # the bound is far below the momentum the floor and the impulse move, so a
        # lost or doubled impulse would show
        assert np.all(run["bound"][..., moving] <= 1e-10 * run["stake"][..., moving])
    event("top contact opened" if single["opened"] else "top contact stayed closed")
    event("gravity 0" if scene.gravity == 0 else "gravity > 0")
