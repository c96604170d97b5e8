"""Killing a run or a sweep mid-way never leaves a partial result that a later
step would read as complete: runs are built in hidden staging folders and
published by rename (a sweep's scene with its record.json written inside the
staging folder first), so a scene folder is either complete, record included,
or absent; a rerun clears what the killed one left and computes only what is
missing."""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from granchain import RunRecord, Scene, store
from granchain.engines.lammps import names
from granchain.jobs import sweep
import folders

# Waiting for a state of the killed process: it reaches it within seconds on
# any machine that runs the suite; the limit only keeps a broken run from
# hanging the suite.
DEADLINE_S = 120


POLL_S = 0.02


FIRST_DUMP = names.PROBE_DUMP.format(k=0)   # there once LAMMPS runs


def granchain(*args):
    return [sys.executable, "-m", "granchain", *args]


def tree(root: Path) -> dict:
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}


def visible(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if not p.name.startswith("."))


def wait_until(proc, condition):
    deadline = time.time() + DEADLINE_S
    while time.time() < deadline:
        found = condition()
        if found:
            return found
        assert proc.poll() is None, "the process ended before the state to kill it in"
        time.sleep(POLL_S)
    raise AssertionError("the process never reached the state to kill it in")


def kill(proc):
    """SIGKILL the command and every process it started (its own process group)."""
    assert proc.poll() is None, "already finished: the kill would not be mid-way"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def start(*args):
    return subprocess.Popen(granchain(*args), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def complete_run(folder: Path) -> bool:
    """What a later step needs of a run: scene.json and record.json marked ok, probes and
    fits that read."""
    try:
        scene = json.loads((folder / "scene.json").read_text())
        json.loads((folder / "fit.json").read_text())
        with np.load(folder / "probes.npz") as probes:
            probes[probes.files[0]]
        rec = RunRecord.load(folder)
    except (OSError, ValueError, KeyError):
        return False
    return scene["status"] == "ok" and rec.ok


def _folders(scenes: Path) -> list[Path]:
    return [p for p in scenes.iterdir() if p.is_dir() and not p.name.startswith(".")]


def _index(out: Path) -> tuple[dict, dict]:
    """sweep.json's and sweep.csv's status of each scene, by key (both must parse)."""
    doc = json.loads((out / sweep.INDEX_JSON).read_text())
    with open(out / sweep.INDEX_CSV, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return ({e["key"]: e for e in doc["scenes"]}, {r["key"]: r["status"] for r in rows})


def test_a_killed_run_leaves_the_earlier_run(tmp_path):
    out = tmp_path / "run"
    earlier = subprocess.run(granchain("run", "--grains", "200", "--quiet", "--out", str(out)),
                             capture_output=True, text=True, timeout=300)
    assert earlier.returncode == 0, earlier.stderr
    before = tree(out)

    # 2000 grains take ~15 s; killed once LAMMPS has written its first dump
    proc = start("run", "--grains", "2000", "--quiet", "--out", str(out))
    staging = wait_until(proc, lambda: [p for p in (tmp_path / ".staging").glob("run.partial-*")
                                        if (p / FIRST_DUMP).exists()])
    time.sleep(0.5)   # well inside the run: LAMMPS and the reference are computing
    kill(proc)

    assert tree(out) == before                    # the earlier run, byte for byte
    assert visible(tmp_path) == ["run"]           # nothing else that looks like a result
    assert staging[0].exists()                    # the killed run's staging, hidden

    again = subprocess.run(granchain("run", "--grains", "200", "--quiet", "--out", str(out)),
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert complete_run(out)
    assert json.loads((out / "scene.json").read_text())["inputs"]["grains"] == 200
    # the rerun cleared the killed run's staging (its process is gone, so its lock is free)
    assert folders.entries(tmp_path) == ["run"]


def test_a_killed_sweep_keeps_only_complete_scenes_and_resumes(tmp_path):
    out = tmp_path / "s"
    args = ("sweep", "--grains", "200,300,400", "--jobs", "1", "--quiet", "--out", str(out))
    proc = start(*args)
    scenes = out / "scenes"

    def first_done_and_second_running():
        if not scenes.is_dir():
            return None
        done = [p for p in _folders(scenes) if sweep.finished(p) is not None]
        running = [p for p in (scenes / ".staging").glob("*.partial-*") if (p / FIRST_DUMP).exists()]
        return done if done and running else None

    done = wait_until(proc, first_done_and_second_running)
    kill(proc)                                    # mid-way through the second scene

    # every scene folder left is a complete run; nothing half-written is under its own name
    published = _folders(scenes)
    assert published and all(complete_run(p) for p in published)
    assert not [p for p in published if p.name.endswith(".failed")]
    # the index parses and calls a scene done only where its folder is complete
    entries, csv_status = _index(out)
    assert len(entries) == 3 and csv_status == {k: e["status"] for k, e in entries.items()}
    for k, e in entries.items():
        assert e["status"] in ("ok", "pending")
        if e["status"] == "ok":
            assert sweep.finished(scenes / k) is not None and complete_run(scenes / k)
    assert "pending" in csv_status.values()       # killed before the sweep ended
    finished = {p.name for p in _folders(scenes) if sweep.finished(p) is not None}
    assert {p.name for p in done} <= finished
    mtimes = {k: (scenes / k / "scene.json").stat().st_mtime_ns for k in finished}

    res = subprocess.run(granchain(*args), capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    entries, csv_status = _index(out)
    assert set(csv_status.values()) == {"ok"} and all(e["status"] == "ok" for e in entries.values())
    for k, e in entries.items():                  # only the missing scenes were computed
        assert e["source"] == ("cached" if k in finished else "computed")
        assert complete_run(scenes / k)
    for k, mtime in mtimes.items():
        assert (scenes / k / "scene.json").stat().st_mtime_ns == mtime
    # no leftovers: the scene folders and, hidden, the sweep's claim locks
    assert folders.entries(scenes, skip=(store.CLAIMS,)) == sorted(entries)


def test_a_scene_killed_before_its_publication_is_computed_again(tmp_path):
    """A scene's record.json is written inside its staging folder, before the
    rename that publishes it: a kill at any point before that rename, even
    just after the record, leaves the scene's folder absent and only a hidden
    staging folder. The sweep does not count it, reruns exactly that scene and
    clears the staging. A folder under the scene's name that lacks record.json
    (which granchain no longer writes) is not counted either, and is rerun."""
    out = tmp_path / "s"
    grid = [Scene(grains=g, engine="reference") for g in (100, 120)]
    first = sweep.run(grid, out, jobs=1, quiet=True)
    assert not first.failures
    keys = [sweep.key(s) for s in grid]
    scenes = out / "scenes"
    # scene 0 as a worker killed between writing its record and the rename leaves it:
    # complete, record.json included, but still the hidden, locked staging folder
    killed = scenes / ".staging" / f"{keys[0]}.partial-killed"
    killed.parent.mkdir(exist_ok=True)
    (scenes / keys[0]).rename(killed)
    (killed / store.MARKER).unlink()              # publish() writes it just before the rename
    (killed / store.LOCK).write_text("")          # its process is gone: nobody holds the lock
    assert RunRecord.load(killed).ok              # the record was written, yet does not count
    # and a staging folder as a worker killed mid-run leaves it
    stale = scenes / ".staging" / f"{keys[1]}.partial-killed"
    stale.mkdir()
    (stale / store.LOCK).write_text("")           # staging() makes it first; nobody holds it now
    (stale / "probes.0.dump").write_text("ITEM: TIMESTEP\n0\n")
    assert sweep.finished(scenes / keys[0]) is None
    assert sweep.finished(scenes / keys[1]) is not None
    again = sweep.run(grid, out, jobs=1, quiet=True)
    assert [e["source"] for e in again.entries] == ["computed", "cached"]
    assert all(e["status"] == "ok" for e in again.entries)
    assert folders.entries(scenes, skip=(store.CLAIMS,)) == sorted(keys)
    assert all(complete_run(scenes / k) for k in keys)

    # a scene folder without its record (not one granchain writes) is no finished scene
    (scenes / keys[1] / "record.json").unlink()
    assert sweep.finished(scenes / keys[1]) is None
    third = sweep.run(grid, out, jobs=1, quiet=True)
    assert [e["source"] for e in third.entries] == ["cached", "computed"]
    assert all(e["status"] == "ok" for e in third.entries)
    assert folders.entries(scenes, skip=(store.CLAIMS,)) == sorted(keys)
    assert all(complete_run(scenes / k) for k in keys)
