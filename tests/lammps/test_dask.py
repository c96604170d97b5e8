"""Sweeps on Dask: the default local cluster runs a sweep, the batch-job
script is printed by ``--dry-run``, and a cluster without dask-jobqueue says
how to install it."""

import importlib.util
import subprocess
import sys

from sweep_folders import check_complete, index


GRID = ["--grains", "300", "--v-impulse", "1e-3,3e-3,1e-2,3e-2"]


def granchain(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "granchain", *args], capture_output=True,
                          text=True, timeout=600, **kwargs)


def test_the_default_local_cluster_runs_a_sweep(tmp_path):
    out = tmp_path / "L"
    res = granchain("sweep", *GRID, "--out", str(out))
    assert res.returncode == 0, res.stderr
    # the dashboard's address only where it opens one: Dask draws it with bokeh
    has_bokeh = importlib.util.find_spec("bokeh") is not None
    assert ("Dask dashboard: http://127.0.0.1:" in res.stderr) == has_bokeh, res.stderr
    entries = index(out)
    check_complete(out, entries)
    assert all(e["worker"].startswith("tcp://127.0.0.1:") for e in entries)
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
