"""The local cluster's size: the cores this process may use."""

import os
import subprocess
import sys

from granchain.jobs import cluster


def test_the_local_cluster_counts_the_cores_this_process_may_use():
    program = "from granchain.jobs.cluster import usable_cores; print(usable_cores())"
    one = subprocess.run(["taskset", "-c", "0", sys.executable, "-c", program],
                         capture_output=True, text=True, timeout=60)
    assert one.returncode == 0 and one.stdout.strip() == "1"
    assert cluster.usable_cores() == len(os.sched_getaffinity(0))


def test_batch_job_options_are_checked_before_anything_runs(capsys, monkeypatch):
    from granchain import cli
    base = ["sweep", "--out", "x", "--grains", "40", "--engine", "reference"]
    assert cli.main([*base, "--cluster-interface", "lo"]) == 2
    assert "needs --cluster slurm or pbs" in capsys.readouterr().err
    assert cli.main([*base, "--cluster", "slurm", "--cluster-interface", "nosuch0", "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cluster-interface" in err[0] and "lo" in err[0]


def test_a_worker_gets_its_share_of_a_jobs_memory_and_big_scenes_are_refused():
    import pytest
    from granchain.errors import InputError
    from granchain.jobs import costs, run, sweep
    from granchain.model.scene import Scene
    spec = {"memory": "2GB", "cores": 4}
    assert cluster.worker_megabytes(spec) == 500.0
    assert "scene b needs about 501 MB" in str(cluster.too_small(spec, "b", 501.0))
    small, big = (run.prepare(Scene(grains=g, engine="reference")) for g in (40, 100_000))
    need = costs.megabytes(big.plan)
    sweep.check_memory({"memory": f"{need * 1e6 + 1:.0f}", "cores": 1}, [small, big])
    with pytest.raises(InputError, match=f"scene {sweep.key(big)} needs about {need:.0f} MB"):
        sweep.check_memory({"memory": f"{need * 1e6 - 1:.0f}", "cores": 1}, [small, big])
    with pytest.raises(InputError, match="an amount of memory"):
        cluster.worker_megabytes({"memory": "lots", "cores": 1})


def test_a_trajectory_adds_its_frames_twice_to_the_predicted_memory():
    import dataclasses
    from granchain.jobs import costs
    from granchain.model.plan import plan
    from granchain.model.scene import Scene
    base = Scene(grains=2000, engine="reference")
    kept = dataclasses.replace(base, trajectory=50)
    frames = len(plan(kept).schedule.frame_steps)
    extra = costs.megabytes(plan(kept)) - costs.megabytes(plan(base))
    assert abs(extra - costs.FRAME_COPIES * frames * 2000 * 16 / 1e6) < 1e-9
    assert costs.megabytes(plan(base)) > costs.BASE_MB


def test_a_process_knows_its_batch_job(monkeypatch):
    monkeypatch.delenv("SLURM_JOB_ID", raising=False)
    monkeypatch.delenv("PBS_JOBID", raising=False)
    assert cluster.batch_job() is None
    monkeypatch.setenv("SLURM_JOB_ID", "42")
    assert cluster.batch_job() == "42"
