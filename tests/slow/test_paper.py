"""The reproduce pipeline on tiny chains: a killed run that resumes without
recomputing, every file, stable tables."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

from granchain.jobs import paper, sweep

GRAINS = "60"


def reproduce(out, *extra):
    return [sys.executable, "-m", "granchain", "reproduce", "--quick", "--grains", GRAINS,
            "--out", str(out), *extra]


def test_killed_reproduce_resumes_and_writes_everything(tmp_path):
    out = tmp_path / "paper"
    proc = subprocess.Popen(reproduce(out, "--jobs", "1", "--quiet"), stdout=subprocess.DEVNULL,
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
    res = subprocess.run(reproduce(out, "--quiet"), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    for k, t in stamps.items():
        assert (out / "scenes" / k / "scene.json").stat().st_mtime_ns == t
    for name in ("README.md", "exponents.csv", "exponents.json", "crossover.csv", "crossover.json",
                 "fig1_snapshots.png", "fig2_peaks.png", "fig3_exponents_vs_impulse.png",
                 "fig4_exponents_vs_p.png", "crossover.png", "sweep.csv"):
        assert (out / name).stat().st_size > 0, name
    rows = list(csv.DictReader(open(out / "exponents.csv")))
    assert len(rows) == len(paper.QUICK.scenes())
    text = (out / "README.md").read_text()
    assert "| velocity | -0.2500 ± 0.0001 | -0.2500 (Eq. 22) |" in text
    # a rerun with everything stored computes nothing
    again = subprocess.run(reproduce(out), capture_output=True, text=True, timeout=300)
    assert again.returncode == 0 and " 0 computed" in again.stdout
