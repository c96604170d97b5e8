"""A run leaves the process as it found it: the working directory, the
environment, no LAMMPS running after an interrupt, no staging folder behind."""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import granchain
from granchain import Scene
from granchain.engines.lammps import names

DEADLINE_S = 120        # only keeps a broken run from hanging the suite


def test_a_run_in_a_thread_leaves_cwd_and_relative_paths_alone(tmp_path, monkeypatch):
    """While ``granchain.run`` runs in a thread, this thread keeps resolving a
    relative path and reading the working directory: neither ever changes,
    nor does the environment, and the run is ok."""
    here = tmp_path / "here"
    (here / "marker").mkdir(parents=True)
    monkeypatch.chdir(here)
    environ = dict(os.environ)
    done, result = threading.Event(), {}

    def work():
        try:
            result["record"] = granchain.run(Scene(grains=300, v_impulse=0.01),
                                             out=tmp_path / "run")
        finally:
            done.set()

    thread = threading.Thread(target=work)
    thread.start()
    seen = set()
    looks = 0
    while not done.is_set():
        seen.add((os.getcwd(), str(Path("marker").resolve()), Path("marker").is_dir()))
        looks += 1
        time.sleep(0.001)
    thread.join()
    assert seen == {(str(here), str(here / "marker"), True)}
    assert looks > 100                                  # it looked all along the run
    assert result["record"].status == "ok" and result["record"].crosscheck["status"] == "passed"
    assert dict(os.environ) == environ
    assert os.getcwd() == str(here)


INTERRUPTED = textwrap.dedent("""
    import os, signal, sys, threading, time
    from pathlib import Path
    import granchain
    from granchain.engines.lammps import names
    out = Path(sys.argv[1])

    def interrupt():            # Ctrl-C once LAMMPS is well into its run
        while not list((out.parent / ".staging").glob("run.partial-*/" + names.PROBE_DUMP.format(k=0))):
            time.sleep(0.01)
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGINT)

    threading.Thread(target=interrupt, daemon=True).start()
    try:
        granchain.run(granchain.Scene(grains=2000), out=out)
        print("not interrupted")
    except KeyboardInterrupt:
        alive = [t.name for t in threading.enumerate() if t.name == "lammps" and t.is_alive()]
        left = sorted(p.name for p in out.parent.iterdir())
        print("interrupted", alive, left)
    rec = granchain.run(granchain.Scene(grains=100, v_impulse=0.01), out=out)   # LAMMPS again
    print("again", rec.status, sorted(p.name for p in out.parent.iterdir()))
""")


def _as_from_a_terminal():
    """In the child: SIGINT delivered and handled as a terminal's Ctrl-C would be,
    whatever the test runner's process blocks or ignores (both are inherited)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_stops_lammps_and_leaves_no_staging_folder(tmp_path):
    """SIGINT in the middle of a LAMMPS run: KeyboardInterrupt reaches the
    caller only once LAMMPS has stopped (no LAMMPS thread is left), the staging
    folder is gone, and the next run in the same process runs LAMMPS again."""
    out = tmp_path / "runs" / "run"
    out.parent.mkdir()
    res = subprocess.run([sys.executable, "-c", INTERRUPTED, str(out)], capture_output=True,
                         text=True, timeout=DEADLINE_S * 3, preexec_fn=_as_from_a_terminal)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    assert lines[0] == "interrupted [] []", res.stdout
    assert lines[1] == "again ok ['run']", res.stdout


def test_ctrl_c_on_the_command_line_exits_130_and_leaves_nothing(tmp_path):
    """``granchain run`` interrupted by SIGINT mid-run: exit status 130, one
    line on stderr, no folder and no staging folder left, nothing written after."""
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "granchain", "run", "--grains", "2000",
                             "--quiet", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_as_from_a_terminal)
    deadline = time.time() + DEADLINE_S
    while not list((tmp_path / ".staging").glob("run.partial-*/" + names.PROBE_DUMP.format(k=0))):
        assert proc.poll() is None and time.time() < deadline, "LAMMPS never started"
        time.sleep(0.01)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=DEADLINE_S)
    assert proc.returncode == 130, stderr
    assert stderr.strip().splitlines() == ["granchain: interrupted; earlier results are untouched"]
    assert list(tmp_path.iterdir()) == []
    time.sleep(0.5)                                    # nothing left running writes there
    assert list(tmp_path.iterdir()) == []


INTERRUPTED_WAIT = textwrap.dedent("""
    import os, signal, threading, time
    from granchain.engines.lammps.session import Session

    def interrupt():            # Ctrl-C while the caller waits on the worker
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGINT)

    with Session() as session:
        for line in ("units lj", "atom_style atomic", "region box block 0 10 0 10 0 10",
                     "create_box 1 box", "create_atoms 1 single 5 5 5", "mass 1 1.0",
                     "fix move all nve"):
            session.command(line)
        session.start(["run 1000000000"])
        threading.Thread(target=interrupt, daemon=True).start()
        try:
            while not session.join(0.05):
                pass
            print("finished")
        except KeyboardInterrupt:
            print("interrupted", "running" if session.running else "stopped")
    print("closed", session.running)
""")


def test_an_interrupted_wait_still_sees_lammps_running(tmp_path):
    """KeyboardInterrupt while the caller waits on the worker (``join``): the
    worker is still seen running (Python 3.11's ``Thread.join`` takes a live
    thread for stopped when interrupted), so closing the session stops the run
    first, and the process exits cleanly rather than freeing LAMMPS under its
    run."""
    res = subprocess.run([sys.executable, "-c", INTERRUPTED_WAIT], capture_output=True,
                         text=True, timeout=DEADLINE_S, preexec_fn=_as_from_a_terminal)
    assert res.returncode == 0, res.stderr
    assert res.stdout.splitlines() == ["interrupted running", "closed False"], res.stdout
