"""A sweep whose scene fails: the failure is reported, and the others finish; a
sweep of real beads indexes its axes in SI."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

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


def test_a_sweep_of_real_beads_indexes_its_axes_in_si_and_verifies(tmp_path):
    out = tmp_path / "beads"
    res = subprocess.run(granchain("sweep", "--material", "steel", "--diameter", "8 mm",
                                   "--gravity", "0", "--grains", "30",
                                   "--v-impulse", "0.1 m/s:1 m/s:3", "--engine", "reference",
                                   "--out", str(out), "--quiet"),
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    index = json.loads((out / sweep.INDEX_JSON).read_text())
    assert index["units"] == {"v_impulse_m_s": "m/s", "pulse_speed_m_s": "m/s",
                              "peak_velocity_m_s": "m/s", "peak_force_N": "N"}
    rows = sorted(csv.DictReader(open(out / sweep.INDEX_CSV)), key=lambda r: float(r["v_impulse_m_s"]))
    v = np.array([float(r["v_impulse_m_s"]) for r in rows])
    assert v == pytest.approx([0.1, 0.1 * 10 ** 0.5, 1.0]) and {r["status"] for r in rows} == {"ok"}
    # a horizontal chain of Hertz contacts is scale invariant: the solitary wave's
    # speed goes exactly as v^(1/5) and its peak as v, but for the peaks' timing
    # (a fraction of a sample, fitted over the deeper probes) and the overlap's share
    # of the spacing (1e-4 at 1 m/s)
    speed = np.array([float(r["pulse_speed_m_s"]) for r in rows])
    assert np.polyfit(np.log(v), np.log(speed), 1)[0] == pytest.approx(0.2, abs=2e-3)
    peak = np.array([float(r["peak_velocity_m_s"]) for r in rows])
    assert peak / v == pytest.approx(np.full(3, peak[0] / v[0]), rel=1e-3)
    force = np.array([float(r["peak_force_N"]) for r in rows])
    assert np.polyfit(np.log(v), np.log(force), 1)[0] == pytest.approx(1.2, abs=5e-3)   # F ~ v^(6/5)
    check = subprocess.run(granchain("verify", str(out)), capture_output=True, text=True, timeout=120)
    assert check.returncode == 0 and "intact" in check.stderr, check.stdout + check.stderr
