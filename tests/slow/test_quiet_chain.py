"""A quiet chain (no impulse) stays at rest in LAMMPS, to its rounding."""

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.engines.lammps import dumps
from granchain.jobs import run as pipeline


def test_quiet_chain_stays_at_rest(tmp_path):
    s = Scene(grains=1000, v_impulse=0.0, duration=15.0)
    pl = plan(s)
    res = pipeline.run(s, tmp_path / "quiet")
    assert res.status == "ok", res.message
    probes = np.load(tmp_path / "quiet" / "probes.npz")
    steps, snaps, moved = dumps.read_snapshots(tmp_path / "quiet", pl)
    assert probes["time"][-1] == pytest.approx(15.0, abs=pl.dt * pl.budget.sample_every)
    # a carelessly sized table rings at 1e-4 (see the digest); the bar is 5e-7
    assert np.abs(probes["velocity"]).max() <= 5e-7
    assert np.abs(snaps).max() <= 5e-7
    # no grain moves further than that speed carries it over the run
    assert np.abs(moved).max() <= 5e-7 * 15.0
    assert res.summary()["exponents"] == {q: None for q in res.summary()["exponents"]}
