"""A sweep killed mid-way resumes without computing a finished scene again."""

import json
import os
import signal
import subprocess
import sys
import time

from granchain.jobs import sweep


def granchain(*args):
    return [sys.executable, "-m", "granchain", *args]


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
    assert not list((out / "scenes" / ".staging").glob("*.partial-*"))   # the killed run's staging is cleared
    for k, mtime in done.items():             # finished scenes were not recomputed
        assert (out / "scenes" / k / "scene.json").stat().st_mtime_ns == mtime
        assert next(e for e in after if e["key"] == k)["source"] == "cached"
