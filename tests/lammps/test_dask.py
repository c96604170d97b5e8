"""Sweeps on Dask: the default local cluster runs a sweep, over TLS; while it
runs, no port its processes listen on answers a client without its
credentials (and the same probe finds every port of an open cluster); a
running TLS scheduler is reached with --tls-* files; the batch-job script is
printed by ``--dry-run``, naming its credential files; and a cluster without
dask-jobqueue says how to install it."""

import copy
import importlib.util
import json
import operator
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import open_ports
from sweep_folders import check_complete, index


GRID = ["--grains", "300", "--v-impulse", "1e-3,3e-3,1e-2,3e-2"]


def granchain(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "granchain", *args], capture_output=True,
                          text=True, timeout=600, **kwargs)


def test_a_local_clusters_settings_are_its_own_not_the_processs():
    """The local cluster's workers take the sweep's Dask settings (no sampling
    profiler, among others), while the process's configuration stays as it was,
    for any other client it makes meanwhile."""
    import dask.config
    import distributed  # noqa: F401  (its defaults join Dask's configuration)
    from granchain.jobs import cluster
    def settings():
        return {key: copy.deepcopy(dask.config.get(key, None)) for key in cluster.SWEEP_DASK}
    before = settings()
    assert before != cluster.SWEEP_DASK
    with cluster.connect(jobs=1) as client:
        assert settings() == before
        assert client.submit(operator.add, 1, 2).result(timeout=60) == 3
        theirs = client.run(lambda: {key: dask.config.get(key) for key in cluster.SWEEP_DASK
                                     if key.startswith("distributed.worker.")})
        assert list(theirs.values()) == [{k: v for k, v in cluster.SWEEP_DASK.items()
                                          if k.startswith("distributed.worker.")}]
    assert settings() == before


def test_the_default_local_cluster_runs_a_sweep(tmp_path):
    out = tmp_path / "L"
    res = granchain("sweep", *GRID, "--out", str(out))
    assert res.returncode == 0, res.stderr
    # the dashboard's address only where it opens one: Dask draws it with bokeh
    has_bokeh = importlib.util.find_spec("bokeh") is not None
    assert ("Dask dashboard: http://127.0.0.1:" in res.stderr) == has_bokeh, res.stderr
    entries = index(out)
    check_complete(out, entries)
    assert all(e["worker"].startswith("tls://127.0.0.1:") for e in entries)   # TLS, loopback
    again = granchain("sweep", *GRID, "--out", str(out), "--quiet")   # nothing left to do
    assert again.returncode == 0 and {e["source"] for e in index(out)} == {"cached"}


def test_a_batch_job_script_is_printed_by_dry_run(tmp_path):
    res = granchain("sweep", *GRID, "--out", str(tmp_path / "S"), "--cluster", "slurm",
                    "--cluster-jobs", "8", "--cluster-cores", "16", "--cluster-queue", "normal",
                    "--dry-run")
    assert res.returncode == 0, res.stderr
    script = res.stdout
    assert script.startswith("#!/usr/bin/env bash")
    assert "#SBATCH --cpus-per-task=16" in script and "#SBATCH -p normal" in script
    assert "dask_worker" in script and "--nworkers 16" in script and "--nthreads 1" in script
    assert not (tmp_path / "S").exists()                     # nothing run, nothing written
    # TLS: the workers read the credentials from files the script names, never inline
    assert re.search(r"dask_worker tls://\S+:\d+ ", script), script
    files = dict(re.findall(r"--(tls-ca-file|tls-cert|tls-key) (\S+)", script))
    assert set(files) == {"tls-ca-file", "tls-cert", "tls-key"}, script
    assert "PRIVATE KEY" not in script and "CERTIFICATE" not in script
    assert not any(Path(f).exists() for f in files.values())    # the dry run's pair is gone
    assert "--dashboard-address 127.0.0.1:0" in script          # health page on the loopback
    pbs = granchain("reproduce", "--cluster", "pbs", "--dry-run")
    assert pbs.returncode == 0 and "#PBS" in pbs.stdout


def test_without_dask_jobqueue_a_cluster_says_how_to_install_it(tmp_path):
    program = ("import sys; sys.modules['dask_jobqueue'] = None\n"
               "from granchain.cli import main\n"
               f"sys.exit(main(['sweep', '--grains', '300', '--out', {str(tmp_path / 'S')!r}, "
               "'--cluster', 'slurm', '--dry-run']))")
    res = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2
    assert len(res.stderr.splitlines()) == 1 and "pip install 'granchain[cluster]'" in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "S").exists()


SLOW_GRID = ["--grains", "3000", "--v-impulse", "1e-3,3e-3,1e-2,3e-2"]   # ~20 s a scene


def _until_both_slots_compute(proc, out: Path, timeout: float = 240.0) -> None:
    """Wait for two scenes claimed at once (both workers mid-scene)."""
    claims = out / "scenes" / ".claims"
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()[1][-2000:]
        if claims.is_dir() and len(list(claims.iterdir())) >= 2:
            return
        time.sleep(0.2)
    raise AssertionError("the sweep's two workers never computed together")


def _interruptible():
    """In the child: SIGINT handled as a terminal's Ctrl-C would be, whatever
    this test process blocks or ignores (both are inherited)."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_a_running_sweep_answers_no_client_without_its_credentials(tmp_path):
    """Every port the sweep and its worker processes listen on (the scheduler,
    the nannies, the workers, their health pages, MPI's), probed mid-sweep:
    none answers a Dask RPC over plain TCP, nor over TLS without a certificate
    or with a stranger's; the HTTP pages listen on the loopback only. (Then
    Ctrl-C: the probe needs the sweep running, not finished.)"""
    out = tmp_path / "S"
    proc = subprocess.Popen([sys.executable, "-m", "granchain", "sweep", *SLOW_GRID, "--jobs", "2",
                             "--out", str(out), "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_interruptible)
    try:
        _until_both_slots_compute(proc, out)
        pids = open_ports.tree(proc.pid)
        ports = open_ports.listening(pids)
        found = open_ports.strangers_answer(ports)
        pages = open_ports.http(list(ports))
        # it was probed while it ran: the same processes, listening on the same ports
        assert proc.poll() is None
        assert set(ports) <= set(open_ports.listening(pids))
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert found == [], found
    assert proc.returncode == 130, stderr[-2000:]
    assert len(pids) >= 3 and len(set(ports.values())) >= 3   # the sweep and its 2 workers
    # scheduler, 2 nannies, 2 workers; the scheduler's and the workers' HTTP pages
    assert len(ports) >= 8 and len(pages) >= 3, (ports, pages)
    assert all(open_ports.on_loopback(ip) for ip, _ in pages), pages


def test_the_probe_finds_every_port_of_an_open_cluster_and_none_of_a_closed_one():
    """The control: the probe above must be able to fail. An insecure local
    cluster (the sweep's before TLS) answers it on its scheduler, nanny and
    worker; a TLS one answers only its credentials."""
    from distributed import LocalCluster
    from granchain.jobs import cluster
    before = set(open_ports.listening(open_ports.tree(os.getpid())))
    answered = {}
    for secure in (False, True):
        security = cluster.temporary_security() if secure else None
        with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                          dashboard_address=":0", security=security,
                          protocol="tls://" if secure else "tcp://") as local:
            ports = [p for p in open_ports.listening(open_ports.tree(os.getpid()))
                     if p not in before]
            found = open_ports.strangers_answer(ports)
            answered[secure] = found
            if secure:
                right = set(open_ports.answers(ports, security).values())
                assert {"Scheduler", "Nanny", "Worker"} <= right, right
            assert local.scheduler_address.startswith("tls://" if secure else "tcp://")
    roles = {line.split(" answered ")[1].split(" over ")[0] for line in answered[False]}
    assert roles == {"Scheduler", "Nanny", "Worker"}, answered[False]
    assert all(line.endswith("over tcp") for line in answered[False])
    assert answered[True] == []


def test_a_sweep_reaches_a_running_tls_scheduler_with_its_files(tmp_path):
    """``dask scheduler`` and ``dask worker`` with a certificate of their own:
    a sweep given the files (--tls-ca-file, --tls-cert, --tls-key) runs on
    them; without them it is refused on one line before anything runs."""
    dask = str(Path(sys.executable).parent / "dask")
    cert, key = open_ports.write_credentials(tmp_path)
    tls = ["--tls-ca-file", cert, "--tls-cert", cert, "--tls-key", key]
    sched_file = tmp_path / "scheduler.json"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__DAEMON": "True"}
    procs = [subprocess.Popen([dask, "scheduler", "--protocol", "tls", "--host", "127.0.0.1",
                               "--port", "0", "--no-dashboard", "--scheduler-file", str(sched_file),
                               *tls], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              env=env)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        assert address.startswith("tls://127.0.0.1:")
        procs.append(subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--nworkers",
                                       "1", "--host", "127.0.0.1", "--no-dashboard", *tls],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      env=env))
        refused = granchain("sweep", *GRID, "--out", str(tmp_path / "R"), "--scheduler", address)
        assert refused.returncode == 2
        lines = refused.stderr.strip().splitlines()
        assert len(lines) == 1 and "--tls-ca-file" in lines[0] and "--tls-cert" in lines[0], lines
        assert not (tmp_path / "R").exists()
        out = tmp_path / "S"
        res = granchain("sweep", *GRID, "--out", str(out), "--scheduler", address, *tls,
                        "--quiet")
        assert res.returncode == 0, res.stderr
        entries = index(out)
        check_complete(out, entries)
        assert all(e["worker"].startswith("tls://127.0.0.1:") for e in entries)
        # in this process: the files reach the client alone, not Dask's configuration
        import dask.config
        from granchain.jobs import cluster
        reached = cluster.Scheduler.checked(address, cert, cert, key)
        keys = [k for k, _ in reached.config]
        before = {k: copy.deepcopy(dask.config.get(k, None)) for k in keys}
        assert before != dict(reached.config)
        with cluster.connect(scheduler=reached) as client:
            assert {k: dask.config.get(k, None) for k in keys} == before
            assert client.submit(operator.add, 1, 2).result(timeout=60) == 3
    finally:
        for p in procs[::-1]:
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
