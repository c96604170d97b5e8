"""The reproduce pipeline on tiny chains and a few of the paper's scenes: a
killed run that resumes without recomputing, every file, stable tables. The
figures are the quick plan's with fewer impulses and values of p (nine scenes
of 60 grains, where the quick plan has 61), made by the library's
``paper.reproduce`` in a process of its own."""

import csv
import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time

from granchain.jobs import paper, sweep

FIGURES = dataclasses.replace(paper.QUICK, grains=60, fig3_p=(1.5, 2.0),
                              impulses=(1e-3, 1e-1, 1.0, 10.0), fig4_p=(1.2, 1.5),
                              fig1_impulses=(1e-3, 1.0, 10.0), crossover_impulses=(1e-3, 1.0))
PROGRAM = """
import dataclasses, sys
from pathlib import Path
from granchain.jobs import paper
figures = dataclasses.replace(paper.QUICK, **{fields!r})
res = paper.reproduce(Path(sys.argv[1]), figures=figures, quiet=True,
                      jobs=int(sys.argv[2]) if len(sys.argv) > 2 else None)
print(res["computed"], "computed", res["cached"], "reused", len(res["failures"]), "failed")
""".format(fields={f: getattr(FIGURES, f) for f in ("grains", "fig3_p", "impulses", "fig4_p",
                                                     "fig1_impulses", "crossover_impulses")})


def reproduce(out, *jobs):
    return [sys.executable, "-c", PROGRAM, str(out), *jobs]


def test_killed_reproduce_resumes_and_writes_everything(tmp_path):
    out = tmp_path / "paper"
    proc = subprocess.Popen(reproduce(out, "1"), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    index = out / sweep.INDEX_JSON
    finished, deadline = [], time.time() + 120
    while time.time() < deadline and len(finished) < 3:
        time.sleep(0.1)
        try:
            finished = [e["key"] for e in json.loads(index.read_text())["scenes"] if e["status"] == "ok"]
        except (OSError, ValueError):
            pass
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert len(finished) >= 3
    assert not (out / "README.md").exists()          # killed before the figures
    stamps = {k: (out / "scenes" / k / "scene.json").stat().st_mtime_ns for k in finished}
    res = subprocess.run(reproduce(out), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    for k, t in stamps.items():
        assert (out / "scenes" / k / "scene.json").stat().st_mtime_ns == t
    for name in ("README.md", "exponents.csv", "exponents.json", "crossover.csv", "crossover.json",
                 "fig1_snapshots.png", "fig2_peaks.png", "fig3_exponents_vs_impulse.png",
                 "fig4_exponents_vs_p.png", "crossover.png", "sweep.csv"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader(open(out / "exponents.csv")))
    assert len(rows) == len(FIGURES.scenes()) == 9
    text = (out / "README.md").read_text()
    assert "| velocity | -0.2500 ± 0.0001 | -0.2500 (Eq. 22) |" in text
    # the worker-minutes, split into LAMMPS's, the reference's and the rest: the sums of the
    # scenes' recorded timings, each printed to 0.1 min (so the parts add up to 0.15)
    spent = re.search(r"took ([\d.]+) worker-minutes: LAMMPS ([\d.]+) of them, the reference "
                      r"([\d.]+), and ([\d.]+) the rest", text)
    assert spent, text[:600]
    worker, lammps, ref, rest = map(float, spent.groups())
    timings = [json.loads(p.read_text())["timings"] for p in (out / "scenes").glob("*/record.json")]
    assert len(timings) == 9
    for printed, key in ((worker, "total_s"), (lammps, "engine_s"), (ref, "reference_s")):
        assert abs(printed - sum(t[key] for t in timings) / 60) <= 0.05, (printed, key)
    assert abs(lammps + ref + rest - worker) <= 0.15
    # a rerun with everything stored computes nothing
    again = subprocess.run(reproduce(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and again.stdout.startswith("0 computed 9 reused 0 failed")


def test_rerunning_reproduce_over_a_shared_folder_keeps_it_intact(tmp_path):
    """The README's first command and then its second, in that order, on a copy:
    a reproduction declared shared (``granchain share``), reproduced again (every
    scene reused, but its README and index written anew: their timings move), is
    declared again by the job itself, so ``granchain verify`` finds it intact."""
    out = tmp_path / "paper"
    assert subprocess.run(reproduce(out), capture_output=True, timeout=600).returncode == 0
    granchain = [sys.executable, "-m", "granchain"]
    assert subprocess.run([*granchain, "share", str(out)], capture_output=True).returncode == 0
    before = (out / "README.md").read_text(), (out / "shared.json").read_text()
    res = subprocess.run(reproduce(out), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and "0 computed" in res.stdout, res.stdout + res.stderr
    assert (out / "README.md").read_text() != before[0]       # written anew
    assert (out / "shared.json").read_text() != before[1]     # and declared again
    check = subprocess.run([*granchain, "verify", str(out)], capture_output=True, text=True)
    assert check.returncode == 0 and "intact" in check.stderr, check.stdout + check.stderr
