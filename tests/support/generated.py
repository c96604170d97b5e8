"""Generated scenes for the property tests (hypothesis): strategies that spread
draws evenly over each input's range, and the plans of the scenes the model
accepts. Shared by tests/unit/test_properties.py, tests/slow/test_momentum.py
and tests/lammps/test_decks_run.py (``pythonpath`` in pyproject.toml)."""

import dataclasses

import numpy as np
from hypothesis import assume, event
from hypothesis import strategies as st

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
