import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from granchain import Scene
from granchain.errors import InputError
from granchain.jobs import sweep


def test_axis_syntax():
    assert sweep.parse_axis("--p", "1.2,1.5,2.0") == [1.2, 1.5, 2.0]
    v = sweep.parse_axis("--v-impulse", "1e-3:1e3:13")
    assert len(v) == 13 and v[0] == pytest.approx(1e-3) and v[-1] == pytest.approx(1e3)
    np.testing.assert_allclose(np.diff(np.log10(v)), 0.5)        # two per decade
    assert sweep.parse_axis("--grains", "100:1000:3", integer=True) == [100, 316, 1000]
    assert sweep.parse_axis("--p", "1.5") == [1.5]


@pytest.mark.parametrize("text", ["1,x", "1:2", "0:1:3", "1:2:2.5", "nan", ""])
def test_bad_axis_is_refused(text):
    with pytest.raises(InputError):
        sweep.parse_axis("--p", text)


def test_whole_number_axes_are_not_rounded_silently():
    with pytest.raises(InputError, match="whole numbers"):
        sweep.parse_axis("--grains", "80.6,120", integer=True)


def test_keys_depend_on_inputs_only():
    a, b = Scene(p=1.2), Scene(p=1.2)
    assert sweep.key(a) == sweep.key(b) != sweep.key(Scene(p=1.5))
    scenes = sweep.expand(Scene(grains=100), {"p": [1.2, 1.5], "v_impulse": [1e-3, 1.0]})
    assert len({sweep.key(s) for s in scenes}) == 4


def granchain(*args):
    return [sys.executable, "-m", "granchain", *args]


@pytest.mark.lammps
def test_failed_scene_is_reported_and_others_finish(tmp_path):
    # a 1000-knot table is off the power law by 5e-3 of the signal (a 100-knot one, on the
    # compact deck, lets a contact leave the table: unstable): that scene's cross-check fails
    res = subprocess.run(granchain("sweep", "--grains", "80", "--table-points", "1000,20000",
                                   "--out", str(tmp_path / "s"), "--quiet"),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 1 and "failed" in res.stderr
    index = json.loads((tmp_path / "s" / sweep.INDEX_JSON).read_text())
    # an index entry's status is its run record's status
    assert sorted(e["status"] for e in index["scenes"]) == ["crosscheck_failed", "ok"]


@pytest.mark.lammps
@pytest.mark.slow
def test_killed_sweep_resumes_without_recomputing(tmp_path):
    out = tmp_path / "s"
    args = granchain("sweep", "--grains", "150,200,250,300", "--jobs", "1", "--out", str(out),
                     "--quiet")
    proc = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    index = out / sweep.INDEX_JSON
    deadline = time.time() + 120
    finished = []
    while time.time() < deadline and not finished:
        time.sleep(0.1)
        try:
            finished = [e for e in json.loads(index.read_text())["scenes"] if e["status"] == "ok"]
        except (OSError, ValueError):
            pass
    assert finished, "no scene finished in time"
    os.killpg(proc.pid, signal.SIGKILL)          # the sweep and its workers, mid-run
    proc.wait()
    done = {e["key"]: (out / "scenes" / e["key"] / "scene.json").stat().st_mtime_ns
            for e in finished}
    res = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    after = json.loads(index.read_text())["scenes"]
    assert all(e["status"] == "ok" for e in after) and len(after) == 4
    assert not list((out / "scenes").glob(".*.partial-*"))   # the killed run's staging is cleared
    for k, mtime in done.items():             # finished scenes were not recomputed
        assert (out / "scenes" / k / "scene.json").stat().st_mtime_ns == mtime
        assert next(e for e in after if e["key"] == k)["source"] == "cached"
