import functools

import numpy as np
import pytest

from granchain import store
from granchain.model.plan import plan
from granchain.model.scene import Scene
from granchain.engines.lammps import deck
from granchain.engines.lammps import dumps
from granchain.engines.lammps import names
from granchain.engines.lammps import script
from granchain.engines.lammps import table
from granchain.model import layout as layouts


@functools.cache
def _table_of(scene):
    """The header and rows of the scene's contact table, made once per scene
    (several tests read the same one)."""
    pl = plan(scene)
    text = table.table_text(pl, layouts.layout(pl)).splitlines()
    start = text.index(names.TABLE_KEYWORD)
    header = text[start + 1].split()
    rows = np.array(" ".join(text[start + 3:]).split(), dtype=float).reshape(-1, 4)
    return header, rows


def _table(scene):
    header, rows = _table_of(scene)
    return list(header), rows.copy()


@pytest.mark.parametrize("p", [1.0, 1.2, 1.5, 2.0, 3.0])
def test_table_force_is_minus_energy_derivative(p):
    pl = plan(Scene(grains=300, p=p))
    _, rows = _table(pl.scene)
    r, e, f = rows[:, 1], rows[:, 2], rows[:, 3]
    # knots are even in g = r^2: the centred difference dE/dg is second order,
    # off by dg^2/6 times the third derivative, and F = -dE/dr = -2 r dE/dg
    g = r * r
    dg = (g[-1] - g[0]) / (len(g) - 1)
    dedg = (e[2:] - e[:-2]) / (2 * dg)
    third = np.abs(np.diff(e, 3)) / dg ** 3               # from the table itself
    e3 = np.maximum(np.concatenate([third[:1], third]), np.concatenate([third, third[-1:]]))
    bound = 2 * r[1:-1] * (dg ** 2 / 6) * 2 * e3 + 1e-12 * np.abs(f).max()
    assert np.all(np.abs(-2 * r[1:-1] * dedg - f[1:-1]) <= bound)


def test_table_is_zero_at_contact_and_spans_the_overlaps():
    pl = plan(Scene(grains=300))
    lay = layouts.layout(pl)
    header, rows = _table(pl.scene)
    assert rows[-1, 1] == lay.diameter and rows[-1, 2] == 0.0 and rows[-1, 3] == 0.0
    assert lay.diameter - rows[0, 1] == pytest.approx(pl.bounds.max_overlap, rel=1e-12)
    assert header[:4] == ["N", str(lay.table_length), "RSQ", repr(float(rows[0, 1]))]
    assert len(rows) == lay.table_length


@pytest.mark.parametrize("p", [1.2, 1.5])
def test_table_and_coordinates_are_the_c_library_pow(p):
    """The deck's text must not depend on the CPU: its powers are libm's, value
    by value, not NumPy's vectorised routine (whose last bit depends on AVX-512)."""
    import math
    pl = plan(Scene(grains=300, p=p))
    lay = layouts.layout(pl)
    _, rows = _table(pl.scene)
    delta = lay.diameter - rows[:, 1]
    eta = lay.classes[0]
    assert [eta * math.pow(d, p) for d in delta] == list(rows[:, 3])
    assert [eta / (p + 1.0) * math.pow(d, p + 1.0) for d in delta] == list(rows[:, 2])
    load = np.arange(1, pl.grains + 1) * pl.statics.masses[0] * pl.statics.gravity
    assert [math.pow(x / eta, 1.0 / p) for x in load] == list(pl.statics.overlaps)


def test_deck_is_pure_and_round_trips():
    s = Scene(grains=120)
    pl = plan(s)
    lay = layouts.layout(pl)
    a, b = deck.build(pl), deck.build(pl)
    assert a == b
    data = a[names.DATA].splitlines()
    atoms = data[data.index("Atoms # atomic") + 2:]
    z = np.array([float(line.split()[4]) for line in atoms])
    assert np.array_equal(z, lay.positions)     # 17 digits read back to the same doubles
    inp = a[names.INPUT]
    assert f"pair_style      table spline {lay.table_length}" in inp
    assert f"addforce 0.0 0.0 {s.mass * s.gravity!r}" in inp
    assert f"velocity        top set 0.0 0.0 {s.v_impulse!r} units box" in inp
    runs = [int(line.split()[1]) for line in inp.splitlines() if line.startswith("run ")]
    assert sum(runs) == pl.steps and len(runs) == len(pl.schedule.segment_ends)


def test_segments_cover_the_run_and_its_samples():
    pl = plan(Scene(grains=400))
    ends = pl.schedule.segment_ends
    every = pl.budget.sample_every
    assert ends[-1] == pl.steps and all(e % every == 0 for e in ends[:-1])
    steps = np.concatenate([dumps.expected_probe_steps(pl, k) for k in range(len(ends))])
    assert np.array_equal(steps, np.arange(0, pl.steps + 1, every))
    snaps = sum(script.segment_snapshots(pl), [])
    assert snaps == [int(x) for x in pl.schedule.snapshot_steps]


def test_types_cycle_and_exclusions_cover_non_neighbours():
    pl = plan(Scene(grains=50))
    lay = layouts.layout(pl)
    k = lay.types
    types = list(lay.atom_types)                     # atoms 1..N+1, the floor's last
    assert types[-1] == k + 1
    excluded = set(script.exclusions(pl, lay))
    for n in range(1, pl.grains):            # neighbours interact
        pair = tuple(sorted((types[n - 1], types[n])))
        assert pair not in excluded
    for n in range(1, pl.grains - 1):        # second neighbours never do
        pair = tuple(sorted((types[n - 1], types[n + 1])))
        assert pair in excluded


@pytest.mark.parametrize("name, v_impulse", [("weak", 1e-3), ("intermediate", 1.0), ("strong", 1e3)])
def test_committed_decks_are_what_the_code_writes(name, v_impulse):
    """lammps_inputs/ holds the canonical decks (the paper's scenes, as
    ``granchain reproduce`` writes them); they must not drift from the code."""
    from pathlib import Path
    from granchain.jobs import paper
    folder = Path(__file__).resolve().parents[2] / "lammps_inputs" / name
    assert paper.CANONICAL_DECKS[name] == v_impulse
    files = deck.build(plan(paper.FULL.base().replace(v_impulse=v_impulse)))
    listed = [f.name for f in folder.iterdir() if not f.name.startswith(".")]
    assert sorted([*files, store.MANIFEST]) == sorted(listed)
    for fname, text in files.items():
        assert (folder / fname).read_text() == text, fname
    assert store.check_manifest(folder) == []      # published whole, as reproduce writes it
