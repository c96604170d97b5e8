"""``granchain stress --smoke``: the map, the drift and the scale run, written
and consistent."""

import csv
import json
import subprocess
import sys

import pytest

from granchain.engines import guard
from granchain.jobs import stress as stability


def test_stress_smoke_writes_the_map_and_the_drift(tmp_path):
    out = tmp_path / "stability"
    res = subprocess.run([sys.executable, "-m", "granchain", "stress", "--smoke", "--quiet",
                          "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["chosen_step_inside"] is True
    rows = list(csv.DictReader((out / "map.csv").open()))
    assert {r["engine"] for r in rows} == set(stability.ENGINES)
    refused = [r for r in rows if r["status"] == "refused"]
    # p = 1.5, v_i = 1e4 would press overlaps past half a diameter; p = 3 at 1e4 would not
    assert {(r["p"], r["v_impulse"]) for r in refused} == {("1.5", "10000.0")}
    assert all("validity" in r["cause"] for r in refused)
    for r in (r for r in rows if r["status"] == "ok"):
        # every cell bracketed: stable at dt_max, unstable at dt_unstable, 1 % apart
        assert float(r["dt_max"]) < float(r["dt_unstable"])
        assert float(r["dt_unstable"]) / float(r["dt_max"]) <= 1.0 + 1.01 * stability.RESOLUTION
        assert float(r["margin"]) >= stability.MARGIN and r["chosen_stable"] == "True"
    for name in stability.ENGINES:
        assert (out / f"map_{name}.png").stat().st_size > 10_000
    assert (out / "drift.png").exists() and (out / "README.md").exists()
    drift = {(d["scene"], d["engine"]): d for d in summary["drift"]}
    # LAMMPS and the in-house Verlet are one scheme: same energy record to its rounding floor
    for scene in stability.DRIFT_SCENES:
        a, b = drift[(scene, "lammps")], drift[(scene, "verlet")]
        assert a["stable"] and b["stable"]
        assert a["max_abs_rel_error"] == pytest.approx(b["max_abs_rel_error"], rel=0.05)
        assert a["max_abs_rel_error"] < guard.ENERGY_THRESHOLD
    assert summary["scale"]["status"] == "ok" and summary["scale"]["peak_memory_mb"] > 0
