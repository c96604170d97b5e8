"""The one task runner: every job that computes many scenes hands them here.

A job (``sweep``, ``paper`` through it, ``asymptotics``) says what to compute
and what to make of the results: one ``Task`` per scene (its ``key``, the
folder ``OUT/scenes/<key>``; a label; a cost) and a ``Job`` that loads a
stored result, computes a missing one in a worker, and writes its index. The
runner owns the rest:

- keys: ``key(document)``, the short hash of what names a scene;
- reuse: a stored folder counts only if the job's loader accepts it and its
  files match its manifest (``store.check_manifest``); otherwise it is
  computed again, saying why;
- recovery: what killed attempts left beside a folder is cleared first
  (``store.recover``); a scene is claimed while it is computed
  (``store.claim``), so that two jobs into one folder never compute it twice;
- costs: the costliest tasks are submitted first (Dask priorities), so that
  the last ones to finish are short;
- retries: a worker that dies loses only its attempt; the scheduler gives the
  task to another worker (``cluster.RETRIES`` times on the local cluster) and
  then the scene is reported failed with its cause;
- progress (``progress.Progress``), each finished scene recorded at once
  (``Job.record``) and the index rewritten every ``INDEX_EVERY_S`` and at
  the end, so that a scene costs the same however long the job;
- an interrupt cancels every task, and the job's finished scenes stay.

Scenes run on Dask (``cluster.connect``): the local cluster by default, a
running scheduler, or batch-job workers.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
import time
from pathlib import Path

from . import cluster
from .progress import Progress
from .. import store

SCENES = "scenes"        # OUT/scenes/<key>: one folder per scene
INDEX_EVERY_S = 5.0      # the longest a job's index waits for its finished scenes


def key(document) -> str:
    """A short, stable name for a scene: the hash of ``document`` (what names
    it: inputs, what its plan derives, the job's cache version)."""
    return hashlib.sha256(store.json_text(document).encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True)
class Task:
    """One scene of a job: ``key`` (its folder's name), ``label`` (for progress),
    ``cost`` (its priority: work in atom-steps), and ``payload`` (what the job's
    ``compute`` needs: the scene, the job's own settings)."""

    key: str
    label: str
    cost: float
    payload: object


class Job:
    """What a job tells the runner (subclassed by each job, and pickled to the
    workers with its tasks).

    ``name`` prefixes the Dask keys. ``load(task, folder, source)``: the index
    entry of a stored result the job can reuse, or (None, why not); the runner
    then checks its manifest. ``compute(task, folder)``: compute the scene into
    ``folder`` and return its entry (in a worker; it reports, never raises).
    ``failed(task, message)``: the entry of a scene whose task could not run.
    ``write_index(out, tasks, entries)``: the job's index of every task,
    rewritten at most every ``INDEX_EVERY_S`` and once all are done;
    ``record(out, entry)``: what the job keeps of each finished scene at once,
    at a cost that does not grow with the job (a journal line).
    ``ok(entry)`` and ``note(task, entry)``: what the progress line shows."""

    name = "scene"

    def load(self, task: Task, folder: Path, source: str) -> tuple[dict | None, str | None]:
        raise NotImplementedError

    def compute(self, task: Task, folder: Path) -> dict:
        raise NotImplementedError

    def failed(self, task: Task, message: str) -> dict:
        raise NotImplementedError

    def write_index(self, out: Path, tasks: list[Task], entries: dict) -> None:
        raise NotImplementedError

    def record(self, out: Path, entry: dict) -> None:
        """Nothing by default: the index, rewritten now and then, says it all."""

    def ok(self, entry: dict) -> bool:
        return entry.get("status") == "ok"

    def note(self, task: Task, entry: dict) -> str:
        return "" if self.ok(entry) else f"failed: {task.label}: {entry.get('error')}"


def stored(job: Job, task: Task, folder: Path, source: str = "cached",
           check: bool = True) -> tuple[dict | None, str | None]:
    """The entry of ``task``'s stored result, if the job's loader accepts it
    and (``check``) its files match its manifest; else None and why (None when
    there is nothing to reuse and nothing to say: no folder, a failed scene)."""
    if not folder.exists():
        return None, None
    entry, why = job.load(task, folder, source)
    if entry is None or not check:
        return entry, why
    found = store.check_manifest(folder)
    if found is None:
        return None, "it has no manifest (written before manifests, damage unknown)"
    if found:
        more = f" and {len(found) - 1} more" if len(found) > 1 else ""
        return None, f"it does not match its manifest ({found[0]}{more})"
    return entry, None


def attempt(job: Job, task: Task, folder: Path) -> dict:
    """One attempt at ``task`` in a worker: under the scene's claim, another
    job's result (``shared``) if one was published meanwhile, else the job's
    ``compute``."""
    with store.claim(folder):
        entry, _ = stored(job, task, folder, "shared")
        return entry if entry is not None else job.compute(task, folder)


def worker_address() -> str:
    """The Dask worker this runs on, or ``local``."""
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):   # not on a Dask worker
        return "local"


def run(job: Job, tasks: list[Task], out: Path, jobs: int | None = None,
        scheduler: str | None = None, cluster_spec: dict | None = None, quiet: bool = False,
        stream=sys.stderr) -> dict[str, dict]:
    """Every task whose result is not stored under ``out/scenes`` computed on
    Dask (see the module); the entries of every task, by key."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker
    out = Path(out)
    scenes = out / SCENES
    scenes.mkdir(parents=True, exist_ok=True)
    unique = list({t.key: t for t in tasks}.values())
    for t in unique:               # what killed attempts left (never a live one's)
        store.recover(scenes / t.key)
    entries, todo, damaged = {}, [], []
    for t in unique:
        entry, why = stored(job, t, scenes / t.key)
        if entry is not None:
            entries[t.key] = entry
        else:
            todo.append(t)
            if why is not None:
                damaged.append((t, why))
    progress = Progress(len(unique), len(entries), stream=stream, quiet=quiet)
    job.write_index(out, tasks, entries)
    for t, why in damaged:
        progress.note(f"recomputing scene {t.key} ({t.label}): {why}")
    progress.start()
    try:
        if todo:
            slots = min(jobs or cluster.usable_cores(), len(todo))
            with cluster.connect(jobs=slots, scheduler=scheduler, cluster=cluster_spec) as client:
                link = cluster.dashboard(client)
                if link:
                    progress.note(f"Dask dashboard: {link}")
                # the folder is part of the task's name: on a shared scheduler two
                # jobs into different folders never share a task
                tag = hashlib.sha256(str(out).encode()).hexdigest()[:8]
                futures = {client.submit(attempt, job, t, scenes / t.key,
                                         key=f"{job.name}-{t.key}-{tag}", pure=False,
                                         priority=t.cost): t for t in todo}
                written = time.monotonic()
                try:
                    for fut in as_completed(futures):
                        t = futures[fut]
                        try:
                            entry = fut.result()
                        except KilledWorker as exc:
                            entry = job.failed(t, f"its worker died {cluster.RETRIES + 1} times: "
                                                  f"{exc}")
                        except Exception as exc:   # the task could not run at all
                            entry = job.failed(t, f"{type(exc).__name__}: {exc}")
                        entries[t.key] = entry
                        job.record(out, entry)
                        if time.monotonic() - written >= INDEX_EVERY_S:
                            job.write_index(out, tasks, entries)
                            written = time.monotonic()
                        progress.update(job.ok(entry), job.note(t, entry))
                except BaseException:
                    client.cancel(list(futures), force=True)
                    raise
                finally:
                    job.write_index(out, tasks, entries)     # every scene that finished
    finally:
        progress.close()
    return entries
