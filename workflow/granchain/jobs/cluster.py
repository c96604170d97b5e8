"""Where sweeps run: Dask distributed, on this machine by default, a cluster when there is one.

``connect(...)`` yields a ``distributed.Client``:

- by default an embedded ``LocalCluster`` of one worker process per scene slot,
  as many slots as the cores this process may use (``usable_cores``: its CPU
  affinity and its cgroup's quota), one thread each: a scene in a sweep runs
  its two engines one after the other, so it uses one core;
- with ``scheduler`` a running Dask scheduler (``tcp://host:8786``) and its
  workers;
- with ``cluster`` (``slurm`` or ``pbs``) batch jobs of workers started through
  dask-jobqueue (``pip install 'granchain[cluster]'``): ``jobs`` jobs of
  ``cores`` worker processes each. ``job_script`` shows the script it submits.

Workers start LAMMPS and the reference in a fresh process (Dask spawns its
worker processes; a run forks nothing). A worker that dies loses only the
attempt it was running: the scheduler gives the scene to another worker, at
most ``RETRIES`` times on the local cluster (a running scheduler keeps its own
``distributed.scheduler.allowed-failures``), and the scene is then reported
failed with its cause. A scene that fails by itself returns a record saying
so and is never retried.
"""

from __future__ import annotations

import contextlib
import math
import os
from pathlib import Path

from ..errors import InputError

RETRIES = 2                # attempts after the first when a worker dies under a scene
KINDS = ("slurm", "pbs")
CLUSTER_DEFAULTS = {"jobs": 1, "cores": 8, "memory": "16GB", "walltime": "02:00:00"}


def _die_with_parent() -> None:
    """This process ends when its parent does, even when that one is killed (Linux)."""
    import ctypes
    import signal
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _die_with_sweep_plugin():
    """A Dask plugin for the workers of the local cluster: a sweep that is killed
    takes its workers with it. (The local cluster's nannies run inside the
    sweep's own process, so the worker processes are its children; a running
    scheduler's workers are their owner's and are left alone.)"""
    from distributed.diagnostics.plugin import WorkerPlugin

    class Worker(WorkerPlugin):
        name = "granchain-worker-dies-with-sweep"

        def setup(self, worker):
            _die_with_parent()

    return Worker()


def usable_cores() -> int:
    """Cores this process may run on: its CPU affinity, capped by its cgroup's
    CPU quota (cgroup v2 ``cpu.max`` or v1 ``cpu.cfs_quota_us``), at least 1."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:       # not Linux
        cores = os.cpu_count() or 1
    quota = _cgroup_quota()
    if quota is not None:
        cores = min(cores, max(1, math.floor(quota)))
    return max(1, cores)


def _cgroup_quota() -> float | None:
    """The cgroup's CPU quota in cores, or None where there is none."""
    try:
        text = Path("/sys/fs/cgroup/cpu.max").read_text().split()
        if text and text[0] != "max":
            return int(text[0]) / int(text[1])
    except (OSError, ValueError, IndexError):
        pass
    try:
        quota = int(Path("/sys/fs/cgroup/cpu/cpu.cfs_quota_us").read_text())
        period = int(Path("/sys/fs/cgroup/cpu/cpu.cfs_period_us").read_text())
        if quota > 0 and period > 0:
            return quota / period
    except (OSError, ValueError):
        pass
    return None


def jobqueue():
    """The dask_jobqueue module, or a refusal saying how to install it."""
    try:
        import dask_jobqueue
    except ImportError:
        raise InputError("cluster", "slurm/pbs", "batch-job workers need dask-jobqueue: "
                                                  "pip install 'granchain[cluster]'") from None
    return dask_jobqueue


def check_interface(name: str) -> None:
    """Refuse a network interface this machine does not have (the scheduler binds
    to it here; the workers, on their nodes, to the interface of that name)."""
    import psutil
    have = sorted(psutil.net_if_addrs())
    if name not in have:
        raise InputError("cluster_interface", name, f"no such network interface here; this "
                                                    f"machine has {', '.join(have)}")


def worker_megabytes(spec: dict) -> float:
    """The memory each worker of a batch cluster has, in MB: a job's memory
    shared by its worker processes, one per core (``batch_cluster``)."""
    from dask.utils import parse_bytes
    try:
        total = parse_bytes(str(spec["memory"]))
    except ValueError:
        raise InputError("cluster_memory", spec["memory"], "expected an amount of memory, "
                                                           "e.g. 4GB or 500MB") from None
    return total / int(spec["cores"]) / 1e6


def too_small(spec: dict, scene: str, need: float) -> InputError:
    """The refusal of a batch cluster ``spec`` whose workers have less memory
    than the ``need`` (MB, ``costs.megabytes``) of the scene named ``scene``."""
    return InputError("cluster_memory", spec["memory"],
                      f"gives each of a job's {spec['cores']} workers "
                      f"{worker_megabytes(spec):.0f} MB, and scene {scene} needs about "
                      f"{need:.0f} MB; give more memory, or fewer cores a job")


def batch_job() -> str | None:
    """The batch job this process runs in (SLURM's or PBS's job id), or None."""
    return os.environ.get("SLURM_JOB_ID") or os.environ.get("PBS_JOBID") or None


def batch_cluster(kind: str, cores: int, memory: str, walltime: str, queue: str | None = None,
                  account: str | None = None, directives=(), python: str | None = None,
                  interface: str | None = None):
    """A dask-jobqueue cluster of ``kind``: each job one worker process per core,
    one thread each (a scene's slot), ``memory`` shared between them;
    ``interface`` the network interface the scheduler and workers bind to."""
    if kind not in KINDS:
        raise InputError("cluster", kind, f"expected one of {', '.join(KINDS)}")
    jq = jobqueue()
    cls = jq.SLURMCluster if kind == "slurm" else jq.PBSCluster
    options = dict(cores=cores, processes=cores, memory=memory, walltime=walltime,
                   job_extra_directives=list(directives),
                   scheduler_options={"dashboard_address": ":0"})
    if queue:
        options["queue"] = queue
    if account:
        options["account"] = account
    if python:
        options["python"] = python
    if interface:
        options["interface"] = interface
    return cls(**options)


def job_script(kind: str, **settings) -> str:
    """The script one batch job of the cluster would run (nothing is submitted)."""
    cluster = batch_cluster(kind, **settings)
    try:
        return cluster.job_script()
    finally:
        cluster.close()


@contextlib.contextmanager
def connect(jobs: int | None = None, scheduler: str | None = None, cluster: dict | None = None):
    """A Client for a sweep (see the module); the local cluster or the batch
    jobs it started are closed on the way out, whatever happens."""
    import dask
    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError("scheduler", scheduler, f"no Dask scheduler answers there ({exc})") \
                from None
        try:
            yield client
        finally:
            client.close()
        return
    with dask.config.set({"distributed.scheduler.allowed-failures": RETRIES,
                          "distributed.worker.daemon": True,
                          # a scene's reference integrator is a Python loop holding the
                          # GIL: the worker's own periodic work (the sampling profiler,
                          # the event loop's 20 ms tick, the system and memory monitors)
                          # takes it from the scene, so it runs rarely here
                          "distributed.worker.profile.enabled": False,
                          "distributed.admin.tick.interval": "1s",
                          "distributed.admin.system-monitor.interval": "5s",
                          "distributed.worker.memory.monitor-interval": "2s",
                          "distributed.logging.distributed": "error"}):
        if cluster is not None:
            settings = dict(cluster)
            count = settings.pop("jobs")
            kind = settings.pop("kind")
            backend = batch_cluster(kind, **settings)
            backend.scale(jobs=count)
        else:
            slots = jobs or usable_cores()
            backend = LocalCluster(n_workers=slots, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", host="127.0.0.1")
        try:
            client = Client(backend)
            if cluster is None:
                client.register_plugin(_die_with_sweep_plugin())
            try:
                yield client
            finally:
                client.close()
        finally:
            backend.close()


def dashboard(client) -> str | None:
    """The dashboard's address, if the scheduler serves one: Dask draws it with
    bokeh where the scheduler runs, and without bokeh the address opens an
    error page, so then there is none to give."""
    def bokeh_there() -> bool:
        import importlib.util
        return importlib.util.find_spec("bokeh") is not None
    try:
        link = client.dashboard_link if client.run_on_scheduler(bokeh_there) else None
    except Exception:   # a scheduler without a dashboard, or one that runs nothing
        return None
    return link or None
