"""Sweeps on Dask under faults: a real scheduler and real workers on 127.0.0.1
(``dask scheduler`` and ``dask worker`` as subprocesses, no mocks) with a
worker killed in the middle of a scene, two sweeps into one folder at once,
and Ctrl-C."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from granchain.jobs import sweep

from sweep_folders import check_complete, index

DASK = str(Path(sys.executable).parent / "dask")


GRID = ["--grains", "300", "--v-impulse", "1e-3,3e-3,1e-2,3e-2"]


@pytest.fixture
def dask_cluster(tmp_path):
    """``dask scheduler`` and two ``dask worker`` processes (one thread each) on
    127.0.0.1; yields (address, worker processes' parents)."""
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "True"}
    procs = [subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        deadline = time.time() + 60
        while not sched_file.exists() and time.time() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen(
                [DASK, "worker", address, "--nthreads", "1", "--nworkers", "1", "--host",
                 "127.0.0.1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL, env=env))
        from distributed import Client
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address
    finally:
        for p in procs[::-1]:
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def running_scene_pid(out: Path, timeout: float = 120.0) -> int:
    """The pid of a worker process building a scene (its staging folder's lock
    holds it), once one is part-way through."""
    deadline = time.time() + timeout
    while time.time() < deadline:
        for lock in (out / "scenes" / ".staging").glob("*.partial-*/.staging.lock"):
            text = lock.read_text().strip() if lock.exists() else ""
            if text and any(lock.parent.glob("probes.0.dump")):   # LAMMPS is running
                return int(text)
        time.sleep(0.05)
    raise AssertionError("no scene was seen running")


def _descendants(pid: int) -> set[int]:
    """Every process below ``pid``, from /proc's parent ids."""
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        parents[int(stat.parent.name)] = int(fields[1])
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        for child, parent in parents.items():
            if parent == p and child not in out:
                out.add(child)
                todo.append(child)
    return out


def _alive(pid: int) -> bool:
    try:
        return "zombie" not in Path(f"/proc/{pid}/status").read_text().lower()
    except OSError:
        return False


def _interruptible():
    """In the child: SIGINT delivered and handled as a terminal's Ctrl-C would be,
    whatever this test process blocks or ignores (both are inherited)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_a_sweep_on_a_running_scheduler_survives_a_killed_worker(tmp_path, dask_cluster):
    out = tmp_path / "S"
    sweep_proc = subprocess.Popen([sys.executable, "-m", "granchain", "sweep", *GRID, "--out",
                                   str(out), "--scheduler", dask_cluster, "--quiet"],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    pid = running_scene_pid(out)
    assert pid != sweep_proc.pid
    os.kill(pid, signal.SIGKILL)                        # a worker dies in the middle of a scene
    time.sleep(0.5)
    assert not Path(f"/proc/{pid}").exists() or "zombie" in Path(f"/proc/{pid}/status").read_text().lower()
    stdout, stderr = sweep_proc.communicate(timeout=600)
    assert sweep_proc.returncode == 0, stderr
    entries = index(out)
    assert len(entries) == 4
    check_complete(out, entries)
    workers = {e["worker"] for e in entries}
    assert all(w.startswith("tcp://127.0.0.1:") for w in workers)   # each computed by a worker
    assert all(e["source"] == "computed" for e in entries)


def test_two_sweeps_into_one_folder_at_once(tmp_path):
    """Overlapping grids, at the same time: both finish, every scene is computed
    once (by one of them; the other finds it done), the index holds the union."""
    out = tmp_path / "S"
    a = subprocess.Popen([sys.executable, "-m", "granchain", "sweep", "--grains", "300",
                          "--v-impulse", "1e-3,3e-3,1e-2", "--out", str(out), "--jobs", "1",
                          "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen([sys.executable, "-m", "granchain", "sweep", "--grains", "300",
                          "--v-impulse", "3e-3,1e-2,3e-2", "--out", str(out), "--jobs", "1",
                          "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    counts = []
    for proc in (a, b):
        stdout, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err
        found = re.search(r"\((\d+) scenes: (\d+) computed, (\d+) computed by another sweep, "
                          r"(\d+) reused, (\d+) failed\)", stdout)
        counts.append([int(x) for x in found.groups()])
    assert [c[0] for c in counts] == [3, 3] and all(c[4] == 0 for c in counts)
    assert sum(c[1] for c in counts) == 4                    # every scene once, by one sweep
    assert sum(c[1] + c[2] + c[3] for c in counts) == 6      # the overlap found done by the other
    entries = index(out)
    assert len(entries) == 4
    check_complete(out, entries)
    assert not list((out / "scenes" / ".staging").glob("*.partial-*"))   # no attempt left half-done


def test_ctrl_c_ends_a_sweep_cleanly(tmp_path):
    """SIGINT mid-sweep: exit 130 with one line, the finished scenes kept whole,
    the local cluster's workers stopped, nothing half-published."""
    out = tmp_path / "S"
    proc = subprocess.Popen([sys.executable, "-m", "granchain", "sweep", "--grains", "800",
                             "--v-impulse", "1e-3:1e-1:10", "--out", str(out), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_interruptible)
    deadline = time.time() + 300
    done = []
    while time.time() < deadline and not done:
        done = [p for p in (out / "scenes").glob("[0-9a-f]*") if sweep.finished(p) is not None] \
            if (out / "scenes").exists() else []
        time.sleep(0.1)
    assert done, "no scene finished in time"
    workers = _descendants(proc.pid)
    assert workers
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted; finished scenes are kept" in stderr.strip().splitlines()[-1]
    time.sleep(2)
    assert not [p for p in workers if _alive(p)]            # the workers are stopped
    for p in (out / "scenes").iterdir():                     # published scenes are whole
        if not p.name.startswith("."):
            assert sweep.finished(p) is not None, p
    assert {p.name for p in done} <= {e["key"] for e in index(out) if e["status"] == "ok"}
