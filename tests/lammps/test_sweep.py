"""A sweep whose scene fails: the failure is reported, and the others finish."""

import json
import subprocess
import sys

from granchain.jobs import sweep


def granchain(*args):
    return [sys.executable, "-m", "granchain", *args]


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
