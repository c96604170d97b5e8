"""Where sweeps run: Dask distributed, on this machine by default, a cluster when there is one.

``connect(...)`` yields a ``distributed.Client``:

- by default an embedded ``LocalCluster`` of one worker process per scene slot,
  as many slots as the cores this process may use (``usable_cores``: its CPU
  affinity and its cgroup's quota), one thread each: a scene in a sweep runs
  its two engines one after the other, so it uses one core;
- with ``scheduler`` a running Dask scheduler (``tls://host:8786``) and its
  workers, reached with Dask's own TLS configuration (``distributed.comm.tls.*``,
  which ``scheduler_security`` checks and the command line's ``--tls-*`` set);
- with ``cluster`` (``slurm`` or ``pbs``) batch jobs of workers started through
  dask-jobqueue (``pip install 'granchain[cluster]'``): ``jobs`` jobs of
  ``cores`` worker processes each. ``job_script`` shows the script it submits.

Every cluster a sweep starts speaks TLS, with credentials made for it alone:
a client, worker or nanny without them gets no answer from its scheduler,
workers or nannies. The local cluster's live in memory
(``Security.temporary()``: a self-signed certificate and its key, handed to
the worker processes it spawns); a batch cluster's are written, owner-only, to
a folder the jobs share (``credentials``: ``OUT/.granchain-tls-XXXXXXXX``, the
sweep's own, removed when it ends), which the job script names
(``--tls-ca-file``, ``--tls-cert``, ``--tls-key``). Their dashboards and
health pages listen on the loopback only.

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
import dataclasses
import ipaddress
import math
import os
import shutil
import socket
import tempfile
from pathlib import Path

from .. import store
from ..errors import InputError

RETRIES = 2                # attempts after the first when a worker dies under a scene
KINDS = ("slurm", "pbs")
CLUSTER_DEFAULTS = {"jobs": 1, "cores": 8, "memory": "16GB", "walltime": "02:00:00"}
CREDENTIALS = store.CREDENTIALS   # a batch cluster's credentials: OUT/.granchain-tls-XXXXXXXX
LOOPBACK_HTTP = "127.0.0.1:0"     # where the dashboards and health pages listen
TLS_SCHEMES = ("tls", "wss")      # the comms that encrypt; tcp, ws, ucx do not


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


BATCH_OPTIONS = ("jobs", "cores", "memory", "walltime", "queue", "account", "interface")


def batch_spec(kind: str | None, slots: int | None = None, scheduler=None,
               **options) -> dict | None:
    """The batch-job cluster of ``kind`` (``KINDS``; None: no batch jobs) and its
    ``options`` (``BATCH_OPTIONS``, each None for its default), checked, or None;
    ``slots`` (the local cluster's, ``--jobs``) and ``scheduler`` are the other
    places a sweep may run, which a batch cluster excludes. InputError names
    the option (``cluster_cores``, ...)."""
    given = [k for k in BATCH_OPTIONS if options.get(k) is not None]
    if kind is None:
        if given:
            raise InputError(f"cluster_{given[0]}", options[given[0]], "needs --cluster slurm or pbs")
        return None
    if kind not in KINDS:
        raise InputError("cluster", kind, f"expected one of {', '.join(KINDS)}")
    if scheduler is not None:
        raise InputError("scheduler", str(scheduler), "give --scheduler or --cluster, not both")
    if slots is not None:
        raise InputError("jobs", slots, "sizes the local cluster; with --cluster use "
                                        "--cluster-jobs and --cluster-cores")
    for key in ("jobs", "cores"):
        value = options.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < 1):
            raise InputError(f"cluster_{key}", value, "expected a whole number >= 1")
    jobqueue()                               # refused here, with how to install it
    spec = {**CLUSTER_DEFAULTS, "kind": kind}
    if options.get("interface") is not None:
        check_interface(options["interface"])
    spec.update({k: options[k] for k in given})
    return spec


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
                  interface: str | None = None, *, security):
    """A dask-jobqueue cluster of ``kind``: each job one worker process per core,
    one thread each (a scene's slot), ``memory`` shared between them;
    ``interface`` the network interface the scheduler and workers bind to;
    ``security`` the cluster's TLS credentials, files the jobs can read
    (``credentials``): the scheduler listens on ``tls://`` and the job script
    gives each worker ``--tls-ca-file``, ``--tls-cert`` and ``--tls-key``. The
    dashboards and health pages listen on the loopback: the scheduler's on this
    node, each worker's (no dashboard, its health page) on its own."""
    import dask
    if kind not in KINDS:
        raise InputError("cluster", kind, f"expected one of {', '.join(KINDS)}")
    jq = jobqueue()
    cls = jq.SLURMCluster if kind == "slurm" else jq.PBSCluster
    configured = dask.config.get(f"jobqueue.{kind}.worker-extra-args", None) or []
    options = dict(cores=cores, processes=cores, memory=memory, walltime=walltime,
                   job_extra_directives=list(directives), security=security, protocol="tls://",
                   scheduler_options={"dashboard_address": LOOPBACK_HTTP},
                   worker_extra_args=[*configured, "--no-dashboard",
                                      "--dashboard-address", LOOPBACK_HTTP])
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
    """The script one batch job of the cluster would run (nothing is submitted).
    Its credentials are a throwaway pair, deleted once the script is made: a
    sweep's script names its own, ``OUT/.granchain-tls-XXXXXXXX/``."""
    with credentials(Path(tempfile.gettempdir())) as security:
        cluster = batch_cluster(kind, security=security, **settings)
        try:
            return cluster.job_script()
        finally:
            cluster.close()


def temporary_security():
    """Credentials for one cluster, in memory: a self-signed certificate that is
    its own authority, and its key (``distributed.Security.temporary``, which
    needs the ``cryptography`` package); encryption required."""
    from distributed import Security
    return Security.temporary()


@contextlib.contextmanager
def credentials(shared: Path):
    """A ``distributed.Security`` whose certificate and key are files in a new
    folder under ``shared`` (``.granchain-tls-XXXXXXXX``, mode 0700, the files
    0600), where batch jobs that see ``shared`` read them; the folder is
    removed on the way out, whatever happens."""
    from distributed import Security
    made = temporary_security()
    folder = Path(tempfile.mkdtemp(prefix=CREDENTIALS, dir=os.path.abspath(shared)))
    try:
        paths = {}
        for name, text in (("cert.pem", made.tls_scheduler_cert),
                           ("key.pem", made.tls_scheduler_key)):
            paths[name] = str(folder / name)
            fd = os.open(paths[name], os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "w") as fh:
                fh.write(text)
        cert, key = paths["cert.pem"], paths["key.pem"]
        yield Security(require_encryption=True, tls_ca_file=cert,
                       tls_scheduler_cert=cert, tls_scheduler_key=key,
                       tls_worker_cert=cert, tls_worker_key=key,
                       tls_client_cert=cert, tls_client_key=key)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def on_loopback(host: str) -> bool:
    """``host`` (an address or a name) is this machine's loopback: every
    address it names is (a name that does not resolve is not)."""
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        pass
    try:
        found = {info[4][0] for info in socket.getaddrinfo(host, None)}
    except (OSError, UnicodeError):
        return False
    return bool(found) and all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in found)


def _readable(option: str, path: str) -> str:
    """``path`` made absolute, refused (as ``option``) unless it is a file this process reads."""
    full = os.path.abspath(os.path.expanduser(path))
    if not os.path.isfile(full):
        raise InputError(option, path, "no such file")
    if not os.access(full, os.R_OK):
        raise InputError(option, path, "cannot be read")
    return full


def scheduler_security(address: str | None, ca_file: str | None = None, cert: str | None = None,
                       key: str | None = None, insecure: bool = False) -> dict:
    """Dask's configuration for reaching the running scheduler at ``address``
    (``distributed.comm.tls.*``, empty where there is nothing to set), checked:
    a ``tls://`` scheduler needs a CA file and a client certificate (``ca_file``,
    ``cert``, ``key``, or Dask's own configuration of them), files that exist; a
    plain one (``tcp://``) takes no TLS files, and off the loopback is refused
    unless ``insecure``: whoever reaches it runs code as its workers' owner."""
    from distributed.comm.addressing import parse_address, parse_host_port
    given = {"tls_ca_file": ca_file, "tls_cert": cert, "tls_key": key, "insecure": insecure or None}
    if address is None:
        first = next((k for k, v in given.items() if v is not None), None)
        if first is not None:
            raise InputError(first, given[first], "is for a running scheduler: give --scheduler "
                                                  "(the clusters a sweep starts make their own "
                                                  "credentials)")
        return {}
    try:
        scheme, location = parse_address(address)
        host, _ = parse_host_port(location, 8786)
    except (ValueError, TypeError):
        raise InputError("scheduler", address, "expected an address such as "
                                               "tls://head-node:8786") from None
    if key is not None and cert is None:
        raise InputError("tls_key", key, "is the key of --tls-cert: give it too")
    if scheme not in TLS_SCHEMES:
        if ca_file or cert:
            raise InputError("scheduler", address, f"is a plain {scheme}:// address, and "
                                                   "--tls-ca-file, --tls-cert, --tls-key are for "
                                                   "a TLS one: write it tls://HOST:PORT")
        if not insecure and not on_loopback(host):
            raise InputError("scheduler", address, f"is a plain {scheme}:// scheduler off the "
                                                   "loopback: anyone who reaches it runs code as "
                                                   "its workers' owner; give tls://HOST:PORT with "
                                                   "--tls-ca-file, --tls-cert and --tls-key, or "
                                                   "--insecure to use it all the same")
        return {}
    import dask
    # each setting from its option, else from Dask's own configuration (the key
    # too, unless the certificate is the option's: the key of another is no use)
    config = {}
    for name, option, value in (("ca-file", "tls_ca_file", ca_file),
                                ("client.cert", "tls_cert", cert),
                                ("client.key", "tls_key", key)):
        name = f"distributed.comm.tls.{name}"
        if value is not None:
            config[name] = _readable(option, value)
        elif option != "tls_key" or cert is None:
            config[name] = dask.config.get(name, None)
            if config[name] and "\n" not in config[name] and not os.path.isfile(config[name]):
                raise InputError("scheduler", address, f"Dask's {name} names {config[name]}, "
                                                       "which is no file")
        else:
            config[name] = None
    if not (config["distributed.comm.tls.ca-file"] and config["distributed.comm.tls.client.cert"]):
        raise InputError("scheduler", address, "is a TLS scheduler: give its authority and this "
                                               "client's certificate, --tls-ca-file and "
                                               "--tls-cert (and --tls-key unless the certificate "
                                               "file holds the key), or Dask's "
                                               "distributed.comm.tls.ca-file and .client.cert")
    return {**config, "distributed.comm.require-encryption": True}


@dataclasses.dataclass(frozen=True)
class Scheduler:
    """A running scheduler as checked (``scheduler_security``): its ``address`` and
    the Dask configuration that reaches it (``config``: its TLS files), which
    ``connect`` sets for the sweep's client alone, never for the process."""

    address: str
    config: tuple = ()

    @classmethod
    def checked(cls, address: str, ca_file: str | None = None, cert: str | None = None,
                key: str | None = None, insecure: bool = False) -> "Scheduler":
        return cls(address, tuple(scheduler_security(address, ca_file, cert, key,
                                                     insecure).items()))

    def __str__(self) -> str:
        return self.address


# Dask's settings for a sweep's own cluster. A scene's reference integrator is a
# Python loop holding the GIL: the worker's own periodic work (the sampling
# profiler, the event loop's 20 ms tick, the system and memory monitors) takes it
# from the scene, so it runs rarely here.
SWEEP_DASK = {
    "distributed.scheduler.allowed-failures": RETRIES,
    "distributed.worker.daemon": True,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "2s",
    "distributed.logging.distributed": "error"}


@contextlib.contextmanager
def connect(jobs: int | None = None, scheduler: str | None = None, cluster: dict | None = None,
            shared: Path | None = None):
    """A Client for a sweep (see the module); the local cluster or the batch
    jobs it started are closed on the way out, whatever happens, and a batch
    cluster's credentials removed: a folder under ``shared`` (the sweep's out
    folder, which the jobs share; by default the current folder)."""
    import dask
    from distributed import Client, LocalCluster, Security
    # Dask's configuration is the process's: it is set only while the client, the
    # local cluster or the batch jobs are made (each keeps what it read), never while
    # the sweep runs, when another client of the process would read it too
    if scheduler is not None:     # its security: Scheduler.config (scheduler_security)
        if not isinstance(scheduler, Scheduler):
            scheduler = Scheduler.checked(scheduler)
        with dask.config.set(dict(scheduler.config)):
            security = Security()
        try:
            client = Client(scheduler.address, timeout="20s", security=security)
        except (OSError, TimeoutError) as exc:
            raise InputError("scheduler", scheduler.address,
                             f"no Dask scheduler answers there ({exc})") from None
        try:
            yield client
        finally:
            client.close()
        return
    with contextlib.ExitStack() as stack:
        with dask.config.set(SWEEP_DASK):
            if cluster is not None:
                settings = dict(cluster)
                count = settings.pop("jobs")
                kind = settings.pop("kind")
                security = stack.enter_context(credentials(Path(shared or os.getcwd())))
                backend = batch_cluster(kind, security=security, **settings)
                stack.callback(backend.close)          # before its credentials go
                backend.scale(jobs=count)
            else:
                slots = jobs or usable_cores()
                backend = LocalCluster(n_workers=slots, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", protocol="tls://",
                                       security=temporary_security(),
                                       dashboard_address=LOOPBACK_HTTP)
                stack.callback(backend.close)
            client = Client(backend)
            stack.callback(client.close)
            if cluster is None:
                client.register_plugin(_die_with_sweep_plugin())
        yield client


def dashboard(client) -> str | None:
    """The dashboard's address, if the scheduler serves one: Dask draws it with
    bokeh where the scheduler runs, and without bokeh the address opens an
    error page, so then there is none to give. The address is the one it
    listens on (the loopback, for the clusters a sweep starts), or the
    scheduler's host where it listens on every interface."""
    def served(dask_scheduler=None) -> tuple[str, int] | None:
        import importlib.util
        server = getattr(dask_scheduler, "http_server", None)
        if importlib.util.find_spec("bokeh") is None or server is None:
            return None
        return str(server.address), int(server.port)
    try:
        found = client.run_on_scheduler(served)
    except Exception:   # a scheduler without a dashboard, or one that runs nothing
        return None
    if not found:
        return None
    from distributed.comm import get_address_host
    from distributed.utils import format_dashboard_link
    host, port = found
    if host in ("", "0.0.0.0", "::"):
        host = get_address_host(client.scheduler.address)
    return format_dashboard_link(host, port)
