"""Faults against whole ``granchain`` commands, in real processes on real files:
SIGKILL at each step of publishing, a full disk and a file-size limit, a
read-only output, an output that is a file, two runs publishing into one
folder at once, files that disagree with each other. Whatever happens the
previous result stays whole, a failure is one line naming the path and the
cause, and ``granchain verify`` tells intact from damaged. The reference
engine runs the scenes: what is tested is the store, not LAMMPS."""

import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from granchain import Scene, run, store
from granchain.jobs import sweep
import folders

# A child reaches the state the test waits for within seconds on any machine
# that runs the suite; the limit only keeps a broken child from hanging it.
DEADLINE_S = 120


SCENE = ["--grains", "100", "--v-impulse", "0.01", "--engine", "reference", "--quiet"]


def granchain(*args, env=None, **kwargs):
    return subprocess.run([sys.executable, "-m", "granchain", *args], capture_output=True,
                          text=True, timeout=DEADLINE_S, env={**os.environ, **(env or {})}, **kwargs)


def start(*args, env):
    return subprocess.Popen([sys.executable, "-m", "granchain", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **env})


def wait_for(path: Path, proc) -> None:
    deadline = time.time() + DEADLINE_S
    while not path.exists():
        assert proc.poll() is None, f"the run ended before {path.name}: {proc.stderr.read()}"
        assert time.time() < deadline, f"the run never wrote {path.name}"
        time.sleep(0.02)


def tree(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def grains(folder: Path) -> int:
    return json.loads((folder / "scene.json").read_text())["inputs"]["grains"]


def one_line_failure(res, *words):
    """Exit 1, one line on stderr holding ``words``, no traceback."""
    assert res.returncode == 1, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert all(w in lines[0] for w in words), lines[0]


@pytest.fixture
def earlier(tmp_path):
    """A run folder holding a complete earlier run (100 grains), and its bytes
    (made in this process: what the tests kill and fault is what comes after)."""
    out = tmp_path / "run"
    assert run(Scene(grains=100, v_impulse=0.01, engine="reference"), out).ok
    return out, tree(out)


@pytest.fixture
def mount(tmp_path):
    """Mount a file system for a test (root and a kernel that lets it); unmounted after."""
    mounted = []

    def make(*args):
        res = subprocess.run(["mount", *args], capture_output=True, text=True)
        if res.returncode != 0:
            pytest.skip(f"cannot mount here ({res.stderr.strip()})")
        mounted.append(args[-1])

    yield make
    for point in reversed(mounted):
        subprocess.run(["umount", "-l", point], capture_output=True)


def _limited(limit: int):
    def child():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)    # write() fails with EFBIG instead
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return child


@pytest.mark.parametrize("step, how, kept", [
    ("sealed", "exchange", 100), ("exchanged", "exchange", 120), ("sealed", "fallback", 100),
    ("moved-aside", "fallback", None), ("published", "fallback", 120)])
def test_a_run_killed_at_each_step_of_publishing(earlier, tmp_path, step, how, kept):
    """SIGKILL between the steps of publishing a run: the folder is the earlier
    run or the new one, whole (absent only between the fallback's two renames,
    and put back by the next run), and the next run leaves nothing beside it."""
    out, before = earlier
    marker = tmp_path / "paused"
    code = ("import sys\nfrom granchain import store, cli\n"
            + ("store.renames._renameat2 = None\n" if how == "fallback" else "")
            + "sys.exit(cli.main(sys.argv[1:]))")
    proc = subprocess.Popen([sys.executable, "-c", code, "run", *SCENE[:-1], "--grains", "120",
                             "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, store.PAUSE_AT: step,
                                            store.PAUSE_MARKER: str(marker)})
    wait_for(marker, proc)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    marker.unlink()
    if kept is None:
        assert not out.exists()
    else:
        assert grains(out) == kept and granchain("verify", str(out)).returncode == 0
        if kept == 100:
            assert tree(out) == before
    again = granchain("run", *SCENE, "--grains", "110", "--out", str(out))
    assert again.returncode == 0, again.stderr
    assert grains(out) == 110 and granchain("verify", str(out)).returncode == 0
    assert folders.entries(tmp_path) == ["run"]


def test_a_file_size_limit_mid_run_fails_on_one_line_and_keeps_the_earlier_run(earlier, tmp_path):
    """A file-size limit (as a full disk) stops the run when it writes its deck:
    one line names the folder and the cause, the earlier run stays whole."""
    out, before = earlier
    res = granchain("run", *SCENE, "--grains", "120", "--out", str(out),
                    preexec_fn=_limited(150_000))
    one_line_failure(res, str(tmp_path / ".staging" / "run.partial-"), "File too large",
                     f"{out} keeps its previous content")
    assert tree(out) == before
    assert folders.entries(tmp_path) == ["run"]


def test_a_full_disk_mid_run_fails_on_one_line_and_keeps_the_earlier_run(tmp_path, mount):
    """On a small tmpfs filled up but for a little room, the run stops where the
    disk is full: one line names the path and the cause, the earlier run stays."""
    disk = tmp_path / "disk"
    disk.mkdir()
    mount("-t", "tmpfs", "-o", "size=8m", "tmpfs", str(disk))
    out = disk / "run"
    first = granchain("run", *SCENE, "--out", str(out))
    assert first.returncode == 0, first.stderr
    before = tree(out)
    free = shutil.disk_usage(disk).free
    (disk / "filler").write_bytes(b"\0" * (free - 400_000))
    res = granchain("run", *SCENE, "--grains", "120", "--out", str(out))
    one_line_failure(res, str(disk), "No space left on device", f"{out} keeps its previous content")
    assert tree(out) == before
    assert granchain("verify", str(out)).returncode == 0
    assert folders.entries(disk) == ["filler", "run"]


def test_a_read_only_output_is_refused_on_one_line(earlier, tmp_path, mount):
    """A run folder on a read-only mount (root ignores permissions, not a
    read-only file system): publishing it fails on one line, the earlier run
    stays; a read-only parent is refused before the run, with status 2."""
    out, before = earlier
    mount("--bind", str(out), str(out))
    mount("-o", "remount,bind,ro", str(out))
    res = granchain("run", *SCENE, "--grains", "120", "--out", str(out))
    one_line_failure(res, f"cannot publish {out}", f"{out} keeps its previous content")
    assert tree(out) == before
    assert folders.entries(tmp_path) == ["run"]
    assert granchain("verify", str(out)).returncode == 0         # reading needs no writes

    parent = tmp_path / "ro"
    parent.mkdir()
    mount("--bind", str(parent), str(parent))
    mount("-o", "remount,bind,ro", str(parent))
    res = granchain("run", *SCENE, "--out", str(parent / "run"))
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert "--out" in res.stderr and "not writable" in res.stderr


def test_an_output_that_is_a_file_is_refused_on_one_line(tmp_path):
    target = tmp_path / "file"
    target.write_text("mine\n")
    for out in (target, target / "run"):
        for command in (["run", *SCENE], ["sweep", *SCENE]):
            res = granchain(*command, "--out", str(out))
            assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
            assert res.stderr.startswith("granchain: --out:") and "Traceback" not in res.stderr
    for bad in (target, tmp_path / "missing"):
        res = granchain("verify", str(bad))
        assert res.returncode == 2 and res.stderr.startswith("granchain: DIR:"), res.stderr
    assert target.read_text() == "mine\n"


def test_two_runs_publishing_into_one_folder_one_wins_whole(earlier, tmp_path):
    """Both runs are held just before they publish, then let go together: one
    wins and its run is the folder, whole; the other exits 1 saying so."""
    out, _ = earlier
    procs = {}
    for n in (120, 130):
        marker = tmp_path / f"paused-{n}"
        procs[n] = (start("run", *SCENE, "--grains", str(n), "--out", str(out),
                          env={store.PAUSE_AT: "sealed", store.PAUSE_MARKER: str(marker)}), marker)
    for proc, marker in procs.values():
        wait_for(marker, proc)
    for _, marker in procs.values():
        marker.unlink()
    results = {n: (proc.wait(timeout=DEADLINE_S), proc.stderr.read()) for n, (proc, _) in procs.items()}
    winners = [n for n, (code, _) in results.items() if code == 0]
    assert len(winners) == 1, results
    loser = next(n for n in results if n not in winners)
    assert results[loser][0] == 1
    assert "was published by another process while this one ran" in results[loser][1]
    assert "Traceback" not in results[loser][1]
    assert grains(out) == winners[0] and granchain("verify", str(out)).returncode == 0
    assert [n for n in folders.entries(tmp_path) if not n.startswith("paused")] == ["run"]


def test_verify_finds_files_that_disagree_with_each_other(earlier, tmp_path):
    """Damage the manifest cannot see (the files altered and the manifest
    written again): fit.json against a refit of peaks.csv, record.json against
    fit.json and scene.json, a failed run's folder with measurements in it, a
    sweep's two indexes against each other."""
    out, _ = earlier
    fit = json.loads((out / "fit.json").read_text())
    fit["exponents"]["velocity"]["exponent"] += 0.01
    (out / "fit.json").write_text(json.dumps(fit))
    scene = json.loads((out / "scene.json").read_text())
    scene["status"] = "unstable"
    (out / "scene.json").write_text(json.dumps(scene))
    store.seal(out)
    res = granchain("verify", str(out))
    assert res.returncode == 1
    assert sorted(line.split(": ", 1)[1].split(" (")[0] for line in res.stdout.splitlines()) == sorted([
        "its velocity exponent", "says status 'unstable', record.json 'ok'",
        "its velocity exponent is not fit.json's"])
    assert f"{out}/fit.json: its velocity exponent" in res.stdout
    assert "is not the fit of peaks.csv" in res.stdout

    failed = tmp_path / "failed"
    shutil.copytree(out, failed)
    for name in ("scene.json", "record.json"):
        doc = json.loads((failed / name).read_text())
        doc["status"] = "engine_error"
        (failed / name).write_text(json.dumps(doc))
    store.seal(failed)
    res = granchain("verify", str(failed))
    assert res.returncode == 1
    assert "peaks.csv: present in a run with status 'engine_error'" in res.stdout

    s = tmp_path / "s"
    (s / "scenes").mkdir(parents=True)
    shutil.copytree(failed, s / "scenes" / "k1")
    row = {"key": "k1", "status": "ok", "inputs": {}, "exponents": {}}
    store.write_json(s / sweep.INDEX_JSON, {"scenes": [row, {**row, "key": "k2"}]})
    store.write_csv(s / sweep.INDEX_CSV, [{"key": "k1", "status": "unstable"}], ["key", "status"])
    res = granchain("verify", str(s))
    assert res.returncode == 1
    for said in ("sweep.csv: lacks scene k2", "sweep.csv: scene k1 has status 'unstable'",
                 "scenes/k2: missing (the index says it is ok)",
                 "sweep.json: scene k1 is ok in the index, 'engine_error' in its record",
                 "sweep.json: scene k1's inputs are not its record's"):
        assert said in res.stdout, res.stdout
