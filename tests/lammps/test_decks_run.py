"""Every generated deck runs in LAMMPS (hypothesis): the steps, the atoms, the
energy record and the dumps are what the plan says."""

import dataclasses
import re
import tempfile
from pathlib import Path

import numpy as np
from hypothesis import assume, event, example, given, settings
from hypothesis import strategies as st

from granchain.engines import registry
from granchain.engines.lammps import deck, names, script
from granchain.engines.lammps import log as lammps_log
from granchain.errors import InputError
from granchain.model import layout as layouts
from granchain.model.plan import Plan, plan
from granchain.model.scene import TABLE_SPACINGS, TABLE_STYLES, Scene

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


def read_dump(path: Path) -> list[tuple[int, dict]]:
    """Frames of a LAMMPS custom dump: (step, {column: values in atom order})."""
    lines = path.read_text().splitlines()
    frames, i = [], 0
    while i < len(lines):
        assert lines[i] == "ITEM: TIMESTEP" and lines[i + 2] == "ITEM: NUMBER OF ATOMS"
        step, atoms = int(lines[i + 1]), int(lines[i + 3])
        columns = lines[i + 8].split()[2:]          # after ITEM: BOX BOUNDS and its 3 lines
        values = np.array([line.split() for line in lines[i + 9:i + 9 + atoms]], dtype=float)
        frames.append((step, dict(zip(columns, values.reshape(atoms, len(columns)).T))))
        i += 9 + atoms
    return frames


def read_thermo(log: str) -> np.ndarray:
    """Rows under the deck's thermo header (lammps_log.ENERGY_COLUMNS) in a LAMMPS log."""
    rows, inside = [], False
    for line in log.splitlines():
        words = line.split()
        if tuple(words) == lammps_log.ENERGY_COLUMNS:
            inside = True
        elif inside:
            try:
                rows.append([float(w) for w in words])
            except ValueError:
                inside = False
    return np.array(rows)


@settings(max_examples=25)
@given(pl=scenes(pairs=("table", "table", "table", "lepton")), k=st.integers(5, 20))
@example(pl=plan(Scene(grains=1, gravity=0.0, v_impulse=1e3, pair="lepton")), k=5)
@example(pl=plan(Scene(grains=200, p=2.7, gravity=3.0, v_impulse=0.01, pair="lepton",
                       compact_deck=False)), k=12)
@example(pl=plan(Scene(grains=300, p=1.0, v_impulse=0.0, compact_deck=False)), k=20)
@example(pl=plan(Scene(grains=100, p=2.0, gravity=0.0, v_impulse=100.0, table_style="linear",
                       table_spacing="r")), k=9)
def test_every_deck_runs_in_lammps(pl, k):
    # half a step short of k steps: ceil() gives exactly k, whatever the rounding of k dt
    short = replace(pl, timestep=pl.dt, duration=(k - 0.5) * pl.dt)
    assert short.steps == k
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        deck.write(short, folder)
        with registry.get("lammps").start(short, folder) as running:
            running.wait(read=False)                   # raises EngineError on LAMMPS's ERROR
        log = (folder / names.LOG).read_text()
        loops = re.findall(r"Loop time of \S+ on \d+ procs for (\d+) steps with (\d+) atoms", log)
        assert loops == [(str(k), str(short.grains + 1))]
        thermo = read_thermo(log)                     # printed at the run's first and last step
        assert [int(row[0]) for row in thermo] == [0, k] and np.all(np.isfinite(thermo))
        probes = read_dump(folder / names.PROBE_DUMP.format(k=0))
        snapshot_dump = folder / names.SNAPSHOT_DUMP.format(k=0)
        assert snapshot_dump.exists() == bool(script.segment_snapshots(short)[0])
        snapshots = read_dump(snapshot_dump) if snapshot_dump.exists() else []
    assert [s for s, _ in probes] == list(range(0, k + 1, short.budget.sample_every))
    assert [s for s, _ in snapshots] == [int(x) for x in short.schedule.snapshot_steps]
    for _, frame in probes + snapshots:
        assert all(np.all(np.isfinite(col)) for col in frame.values())
    for _, frame in snapshots:
        assert np.array_equal(frame["id"], np.arange(1, short.grains + 1))
    _, start = probes[0]
    ids = layouts.sensor_atoms(short)                  # every probe and its neighbours
    assert np.array_equal(start["id"], ids)
    # the start as the scene has it, exactly: the 17-digit dump reads back to the
    # same doubles, LAMMPS reads the data file's coordinates exactly and sets the
    # top grain's velocity to the deck's v_impulse, every other grain's to zero
    assert np.array_equal(start["vz"], np.where(ids == 1, short.scene.v_impulse, 0.0))
    assert np.array_equal(start["z"], layouts.layout(short).positions[ids - 1])
    assert np.all(start["c_disp[3]"] == 0.0)
    event(f"pair {short.scene.pair}, {len(probes)} probe frames, {len(snapshots)} snapshots")
