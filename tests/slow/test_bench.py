"""The benchmark's smoke version, end to end through the command line (~30 s):
it must run, write its outputs, and find what the full benchmark finds."""

import json
import subprocess
import sys


def test_smoke_benchmark(tmp_path):
    out = tmp_path / "bench"
    res = subprocess.run([sys.executable, "-m", "granchain", "bench", "--smoke", "--out", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    s = json.loads((out / "summary.json").read_text())
    points = s["work_precision"]
    assert len(points) >= 10
    assert {p["engine"] for p in points} == {"lammps", "reference"}
    assert all(p["wall_s"] > 0 for p in points)
    assert all(b["holds"] for b in s["budget_check"].values()), s["budget_check"]
    # what the tailored deck saves is work, counted exactly; its wall time on a
    # decks run for a fraction of a second depends on the machine's load (the
    # speed-up, 9.4x, is the full benchmark's figure), so here it must only be faster
    sav = s["savings"]
    work = {k: sav[k]["grains"] * sav[k]["steps"] for k in ("naive", "tailored")}
    assert work["naive"] > 2 * work["tailored"], work
    assert s["tailored_vs_naive_speedup"] > 1
    assert s["savings"]["naive"]["errors"]["v_peak"] <= s["savings"]["tailored"]["errors"]["v_peak"]
    assert s["batch"]["identical"]
    thr = s["throughput"]
    assert s["lammps_window_speedup"] == thr["lammps_window_speedup"] > 0
    assert s["reference_window_speedup"] == thr["reference_verlet_window_speedup"] > 0
    assert s["reference_vs_lammps_throughput"] > 1
    assert thr["window_max_abs_velocity_diff"] < 1e-10      # the window's ring, ~1e-11 (docs/speed.md)
    assert s["mpi"] and s["mpi"][0]["max_rel_velocity_diff"] <= 1e-10
    for name in s["scenes"]:
        assert (out / f"{name}.png").stat().st_size > 10_000
    assert (out / "work_precision.csv").read_text().count("\n") == len(points) + 1
