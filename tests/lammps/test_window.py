"""LAMMPS with the window against LAMMPS on the whole chain, and against the reference."""

import json

import numpy as np

from granchain import Scene, plan
from granchain.engines import registry
from granchain.jobs import run as pipeline
from granchain.model import window
from granchain.engines.lammps import log as lammps_log
from granchain.engines.lammps import names
from granchain.engines.lammps import script
from granchain.model import layout as layouts
from granchain.model import precision


def test_lammps_window_equals_the_whole_chain_within_its_rounding(tmp_path):
    """The two runs differ only in grains ahead of the front (frozen at the deck's
    equilibrium, or ringing with its rounding and the table's) and in the order
    LAMMPS sums forces after each run's fresh neighbour list: each is within
    LAMMPS's rounding floor of the exact motion, so they are within twice that
    of each other."""
    s = Scene(grains=800, v_impulse=1e-3)
    on, off = plan(s), plan(s.replace(window=False))
    text = script.input_text(on, layouts.layout(on))
    assert "neigh_modify    exclude group resting resting" in text
    assert text.count("\nrun ") == sum(len(seg) for seg in script.runs(on)) > len(on.schedule.segment_ends)
    assert "exclude group" not in script.input_text(off, layouts.layout(off))
    a = registry.get("lammps").run(on, tmp_path / "on")
    b = registry.get("lammps").run(off, tmp_path / "off")
    assert a.atom_steps == window.atom_steps(window.blocks(on)) < 0.8 * b.atom_steps
    floor = precision.rounding_floor(on, layouts.layout(on))
    assert np.abs(a.trajectory.velocity - b.trajectory.velocity).max() <= 2.0 * floor
    assert np.abs(a.trajectory.snapshot_velocity - b.trajectory.snapshot_velocity).max() <= 2.0 * floor
    # every snapshot of every run was written once, in order
    assert a.trajectory.snapshot_velocity.shape == b.trajectory.snapshot_velocity.shape


def test_windowed_run_passes_its_crosscheck_and_energy_record(tmp_path):
    """The full pipeline with the window: the energy record, taken relative where a
    grown window adds resting pairs to LAMMPS's tally, conserves energy; the
    cross-check passes against the reference on the same blocks."""
    s = Scene(grains=600, v_impulse=1e-2)
    rec = pipeline.run(s, tmp_path / "run")
    assert rec.status == "ok", rec.message
    assert rec.crosscheck["status"] == "passed"
    steps, totals, _ = lammps_log.read_log(tmp_path / "run" / names.LOG)
    assert list(steps) == [0, *(r.end for seg in script.runs(plan(s)) for r in seg)]
    lammps_energy = json.loads((tmp_path / "run" / "scene.json").read_text())["energy"]["lammps"]
    assert lammps_energy["status"] == "passed"
    assert lammps_energy["checks"] == len(steps)
