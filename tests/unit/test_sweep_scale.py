"""What keeps a sweep of thousands of small scenes engine-bound: batches, the
cost-weighted ETA, the index written fast, and the analysis's shortcuts that
must give the same numbers to the bit."""

import io
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from granchain import store
from granchain.analysis import observables
from granchain.jobs import tasks
from granchain.jobs.progress import Progress
from granchain.model import theory


def _tasks(costs):
    return [tasks.Task(str(i), f"t{i}", c, None) for i, c in enumerate(costs)]


def test_small_scenes_ride_together_and_a_short_job_still_feeds_every_slot():
    got = tasks.batches(_tasks([0.05] * 10000), slots=2)
    assert sorted(t.key for b in got for t in b) == sorted(str(i) for i in range(10000))
    sizes = [sum(t.cost for t in b) for b in got]
    assert max(sizes) <= tasks.BATCH_S + 1e-6 and len(got[0]) > 30     # ~2 s of work a task
    assert len(got) < 10000 / 30
    # 16 LAMMPS scenes of 0.37 s on two slots: four tasks of four, two a slot
    assert [len(b) for b in tasks.batches(_tasks([0.368] * 16), slots=2)] == [4, 4, 4, 4]
    # and never one scene alone where two small ones could ride together
    assert [len(b) for b in tasks.batches(_tasks([0.3, 0.3, 0.3]), slots=2)] == [2, 1]


def test_a_costly_scene_runs_alone_and_first():
    got = tasks.batches(_tasks([0.1, 30.0, 0.1, 5.0]), slots=2)
    assert [t.key for t in got[0]] == ["1"] and [t.key for t in got[1]] == ["3"]


def test_the_eta_is_weighted_by_cost():
    # the costliest scene went first: one scene of four done, 90 % of the work
    p = Progress([9.0, 0.5, 0.3, 0.2], cached=0, stream=io.StringIO())
    p.t0 -= 9.0                                  # 9 s elapsed
    p.update(True, cost=9.0)
    eta = p.line().split("ETA ")[1]
    assert eta == "1s"                           # not the 27 s a count of scenes would say


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=6), st.floats(-2.0, 2.0))
def test_the_peaks_horner_is_numpys_polyval_to_the_bit(coef, x):
    assert observables._horner(coef, x) == float(np.polyval(np.array(coef), x))


def test_the_index_is_one_scene_a_line_and_reads_as_json():
    rows = [store.plain({"key": "a", "v": np.float64(1.5), "m": math.nan}), {"key": "b"}]
    text = store.json_rows({"cache_version": 3, "units": {"v": "m/s"}}, "scenes", rows)
    assert json.loads(text) == {"cache_version": 3, "units": {"v": "m/s"},
                                "scenes": [{"key": "a", "v": 1.5, "m": None}, {"key": "b"}]}
    assert len(text.splitlines()) == 5 and json.loads(store.json_rows({}, "scenes", [])) == {
        "scenes": []}


def test_nesterenko_falls_to_the_sound_speed_and_rises_to_the_unloaded_wave():
    eta, m, d0 = 1e9, 2e-3, 1e-7
    c = theory.sound_speed(1.5, eta, m, d0)
    assert c == pytest.approx(math.sqrt(1.5 * eta * d0 ** 0.5 / m), rel=1e-15)
    assert theory.sound_speed(1.5, eta, m, 0.0) == 0.0
    assert theory.long_wave_speed(1e-12, 1.5, eta, m, d0) == pytest.approx(c, rel=1e-6)
    strong = theory.long_wave_speed(10.0, 1.5, eta, m, 1e-15)
    assert strong == pytest.approx(theory.solitary_speed(10.0, 1.5, eta, m), rel=1e-3)
    speeds = [theory.long_wave_speed(v, 1.5, eta, m, d0) for v in np.geomspace(1e-6, 1.0, 13)]
    assert np.all(np.diff(speeds) > 0)
    # the closed form and its series meet where one hands over to the other
    assert theory._nesterenko_shape(1.0 + 1e-3 - 1e-12) == pytest.approx(
        theory._nesterenko_shape(1.0 + 1e-3 + 1e-12), rel=1e-10)
    assert theory.long_wave_speed(0.1, 2.0, eta, m, d0) is None      # no closed form but Hertz


def test_verify_reads_a_stopped_sweeps_journal_and_finds_a_damaged_line(tmp_path):
    from granchain import verify
    path = tmp_path / "sweep.journal"
    path.write_text('{"key":"a","status":"ok"}\n{"key":"b",\n{"key":"c","status":"ok"}\n{"key":"d"')
    found = []
    assert sorted(verify.runs._journal(path, found)) == ["a", "c"]
    assert found == ["sweep.journal: line 2 does not read"]      # the cut last line is no damage


def test_given_rates_are_read_as_the_environment_names_them(tmp_path, monkeypatch):
    """``GRANCHAIN_RATES`` is read at each call: a process that names another file
    gets that file's rates, without clearing any cache."""
    import json
    from granchain.jobs import rates
    first = rates.rate("lammps")
    other = tmp_path / "rates.json"
    other.write_text(json.dumps({"rates": {"reference": 1.0, "numpy": 2.0, "lammps": 3.0}}))
    monkeypatch.setenv("GRANCHAIN_RATES", str(other))
    assert rates.rate("lammps") == 3.0 != first
