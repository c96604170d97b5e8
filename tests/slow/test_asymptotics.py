"""granchain asymptotics --quick: the files, real properties of the local
exponents and the front, LAMMPS alongside, and a rerun that computes nothing."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granchain.jobs import asymptotics


def command(out, *extra):
    return [sys.executable, "-m", "granchain", "asymptotics", "--quick", "--out", str(out), *extra]


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("asymptotics") / "quick"
    res = subprocess.run(command(out, "--quiet"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    return out


def rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


def local(out, p, v, quantity):
    sel = [r for r in rows(out / "local_exponents.csv") if float(r["p"]) == p
           and float(r["v_impulse"]) == v and r["quantity"] == quantity]
    return (np.array([float(r["depth"]) for r in sel]),
            np.array([float(r["local_exponent"]) for r in sel]),
            np.array([float(r["stderr"]) for r in sel]))


def test_files_and_columns(quick):
    for name in ("README.md", "local_exponents.csv", "local_exponents.png", "front.csv",
                 "front.png", "definitions.csv", "displacement_definitions.png",
                 "fit_ranges.csv", "fit_ranges.png", "lammps.csv", "summary.json", "index.json"):
        assert (quick / name).exists(), name
    with open(quick / "local_exponents.csv") as fh:
        assert next(csv.reader(fh)) == ["p", "v_impulse", "quantity", "depth", "local_exponent",
                                        "stderr"]
    table = rows(quick / "local_exponents.csv")
    study = asymptotics.QUICK
    assert {(float(r["p"]), float(r["v_impulse"])) for r in table} == {
        (p, v) for p in study.ps for v in study.impulses}
    assert {r["quantity"] for r in table} == set(asymptotics.QUANTITIES)
    readme = (quick / "README.md").read_text()
    assert "## Local exponents against depth" in readme and "Failed scenes" not in readme
    # each scene's record names its files relative to its folder, as they are
    records = list((quick / "scenes").glob("*/record.json"))
    assert records
    for rec in records:
        files = json.loads(rec.read_text())["files"]
        assert all(not Path(v).is_absolute() and (rec.parent / v).is_file()
                   for v in files.values()), (rec, files)


def test_local_velocity_exponent_near_the_theory(quick):
    d, a, e = local(quick, 1.5, 1e-3, "velocity")
    # every decade of depth has probes enough for a local exponent
    assert np.all(np.diff(np.log10(d)) < 0.2) and d.min() < 15 and d.max() > 500
    # past the impulse's own transient (h >= 10) each window's slope is good to ~1e-3
    # (measured <= 1e-3); the first grains' windows are curved and noisier
    assert np.all(e[d >= 10] < 2e-3)
    # at p = 3/2 the local exponent falls through Eq. 22's -1/4 between h ~ 300 and
    # ~1000 (it drifts by ~0.007 per factor 3 there): within 0.01 over 200-800
    sel = (d >= 200) & (d <= 800)
    assert sel.sum() >= 5
    assert np.all(np.abs(a[sel] + 0.25) < 0.01)
    # and it moves: at h ~ 10 it is 0.03 above (measured -0.2185 there)
    assert a[np.argmin(np.abs(np.log(d / 10.0)))] > -0.235


def test_nonlinearity_is_invisible_at_weak_impulses(quick):
    # v_i = 1e-3 against 1e-5: same chain, same probes; the difference of the local
    # exponents is the nonlinearity's (measured ~1e-4 at h >= 10)
    for q in ("velocity", "displacement", "rise_time"):
        d1, a1, _ = local(quick, 1.5, 1e-3, q)
        d2, a2, _ = local(quick, 1.5, 1e-5, q)
        assert np.array_equal(d1, d2)
        assert np.max(np.abs(a1 - a2)) < 1e-3, q


def test_front_numbers_converge_to_airy(quick):
    front = rows(quick / "front.csv")
    for measure, tol in (("rise", 0.03), ("width", 0.03)):
        sel = sorted((float(r["depth"]), float(r["ratio"])) for r in front
                     if r["measure"] == measure and float(r["p"]) == 1.5
                     and float(r["v_impulse"]) == 1e-3)
        # measured / Airy approaches 1 with depth (it is ~1.1 at h = 10), within 3 % by
        # the deepest probe of a 1200-grain chain
        assert abs(sel[-1][1] - 1.0) < tol, measure
        assert abs(sel[-1][1] - 1.0) < abs(sel[0][1] - 1.0), measure


def test_lammps_alongside(quick):
    (row,) = rows(quick / "lammps.csv")
    assert row["status"] == "ok" and float(row["max_rel_velocity_diff"]) < float(row["tolerance"])
    # the two engines agree to the cross-check's tolerance (3.5e-5 of the peak): their
    # exponents over the same probes agree to far better than the fits' errors
    assert float(row["velocity_lammps"]) == pytest.approx(float(row["velocity_reference"]),
                                                          abs=2e-3)


def test_rerun_computes_nothing(quick):
    before = (quick / "local_exponents.csv").read_bytes()
    stamps = {p: p.stat().st_mtime_ns for p in (quick / "scenes").glob("*/record.json")}
    res = subprocess.run(command(quick), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "0 computed" in res.stdout and f"{len(stamps)} reused" in res.stdout
    assert {p: p.stat().st_mtime_ns for p in (quick / "scenes").glob("*/record.json")} == stamps
    assert (quick / "local_exponents.csv").read_bytes() == before
    entries = json.loads((quick / "index.json").read_text())["scenes"]
    assert all(e["source"] == "cached" for e in entries)
