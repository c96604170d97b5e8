"""Sweeps: a grid of scenes through the same pipeline, in parallel, resumable.

Each scene is stored under ``OUT/scenes/<key>``, the key a hash of its inputs,
of what the scene derives from them (table, step, probes, run length: a change
in how a scene plans its run makes a new key) and of ``CACHE_VERSION``, raised
whenever the analysis of a run changes meaning.
A scene folder is published only when complete, its record included (see
``store`` and ``record``), so an interrupted sweep keeps every finished scene
and a rerun of the same command computes only what is missing; a scene that
failed is retried, and so is one whose files no longer match its manifest
(truncated, edited, or written before manifests), saying so. ``OUT/sweep.json`` and ``OUT/sweep.csv`` index every scene
of the grid with its status (and the finished scenes of other sweeps into the
same folder), rewritten atomically after each one finishes. Scenes run on Dask
(``cluster``). Sweeps into one folder may run at once: a scene is claimed by
the worker that computes it (``store.claim``), and a staging folder is cleared
only once its process is gone.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from .. import record, store
from ..engines import deck
from ..errors import InputError
from ..model.plan import plan as make_plan
from ..model.scene import Scene

CACHE_VERSION = 3
INDEX_JSON = "sweep.json"
INDEX_CSV = "sweep.csv"
INDEX_LOCK = ".sweep.lock"
QUANTITIES = ("velocity", "displacement", "speed", "width", "rise_time")


def parse_axis(option: str, text: str, integer: bool = False) -> list:
    """Values of one axis: ``a,b,c``, or ``lo:hi:n`` for n log-spaced values from
    lo to hi inclusive, or a single value."""
    def number(t):
        try:
            x = float(t)
        except ValueError:
            raise InputError(option, text, "expected numbers: a,b,c or lo:hi:n (log-spaced)") from None
        if not math.isfinite(x):
            raise InputError(option, text, "expected finite numbers")
        return x

    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError(option, text, "a range is lo:hi:n, n log-spaced values")
        lo, hi, n = number(parts[0]), number(parts[1]), number(parts[2])
        if not (lo > 0 and hi > 0):
            raise InputError(option, text, "a log-spaced range needs lo > 0 and hi > 0")
        if n != int(n) or n < 1:
            raise InputError(option, text, "n in lo:hi:n must be a whole number >= 1")
        values = list(np.geomspace(lo, hi, int(n)))
    else:
        values = [number(t) for t in text.split(",") if t.strip()]
        if not values:
            raise InputError(option, text, "expected at least one value")
    if integer:
        if ":" not in text and any(v != int(v) for v in values):
            raise InputError(option, text, "expected whole numbers")
        values = [int(round(v)) for v in values]   # a log range lands on the nearest ones
    return list(dict.fromkeys(float(v) if not integer else v for v in values))


def expand(base: Scene, axes: dict[str, list]) -> list[Scene]:
    """Every combination of the axes' values, applied to ``base`` (checked)."""
    names = list(axes)
    return [base.replace(**dict(zip(names, combo)))
            for combo in itertools.product(*(axes[n] for n in names))]


def key(scene: Scene) -> str:
    """A short, stable name for a scene: the hash of its inputs and of what its
    plan and deck derive from them (``record.derived``)."""
    pl = make_plan(scene)
    text = store.json_text({"cache": CACHE_VERSION, "inputs": scene.inputs(),
                            "derived": record.derived(pl, deck.layout(pl))})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def finished(folder: Path, check: bool = True) -> record.RunRecord | None:
    """The stored record of a complete scene that passed and, with ``check``,
    whose files match its manifest; or None."""
    return stored(folder, check)[0]


def stored(folder: Path, check: bool = True) -> tuple[record.RunRecord | None, str | None]:
    """A stored scene's record as ``finished`` gives it, and why it is not
    reused when its folder is there but fails (its manifest is missing or its
    files do not match it, its record does not read or is no pass)."""
    if not folder.exists():
        return None, None
    try:
        rec = record.RunRecord.load(folder, probes=False)
    except (OSError, ValueError, KeyError, TypeError):
        return None, "its record does not read"
    if not rec.ok:
        return None, None                      # a failed scene is retried, as ever
    if check:
        found = store.check_manifest(folder)
        if found is None:
            return None, "it has no manifest (written before manifests, damage unknown)"
        if found:
            more = f" and {len(found) - 1} more" if len(found) > 1 else ""
            return None, f"it does not match its manifest ({found[0]}{more})"
    return rec, None


def _run_one(scene: Scene, folder: Path) -> tuple[record.RunRecord, str, str]:
    """Run one scene in a worker; report, never raise. Returns its record, how it
    came (``computed`` here, or ``shared``: another sweep into the same folder
    computed it meanwhile) and the worker's address. A claim on the scene's key
    (``store.claim``) keeps two sweeps from computing it twice."""
    from . import run as one_run
    worker = _worker_address()
    t0 = time.perf_counter()
    with store.claim(folder):
        rec = finished(folder)
        if rec is not None:
            return dataclasses.replace(rec, probes=None), "shared", worker
        try:
            rec = one_run.run_scene(scene, folder, keep_dumps=False, concurrent=False)
        except Exception as exc:   # anything else: this scene fails, the sweep goes on
            rec = failed(scene, f"{type(exc).__name__}: {exc}", time.perf_counter() - t0)
    return dataclasses.replace(rec, probes=None), "computed", worker   # the arrays stay on disk


def _worker_address() -> str:
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):   # not on a Dask worker
        return "local"


def failed(scene: Scene, message: str, seconds: float | None = None) -> record.RunRecord:
    """The record of a scene whose run ended without one of its own (its worker died)."""
    return record.RunRecord(status="engine_error", out=None, inputs=scene.inputs(), derived={},
                            timings={"total_s": seconds}, failure={"kind": "worker",
                                                                   "message": message})


class Progress:
    """One status line on stderr: a bar, counts and an ETA from the scenes run so far."""

    def __init__(self, total: int, cached: int, stream=sys.stderr, quiet=False):
        self.total, self.cached, self.done, self.failed = total, cached, 0, 0
        self.stream, self.quiet = stream, quiet
        self.t0 = time.perf_counter()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def line(self) -> str:
        finished = self.cached + self.done + self.failed
        width = 30
        fill = int(width * finished / self.total) if self.total else width
        computed = self.done + self.failed
        todo = self.total - finished
        elapsed = time.perf_counter() - self.t0
        eta = f"ETA {_clock(elapsed / computed * todo)}" if computed and todo else (
            "done" if not todo else "ETA ...")
        return (f"[{'#' * fill}{'.' * (width - fill)}] {finished}/{self.total} scenes "
                f"({self.cached} cached, {self.failed} failed), {_clock(elapsed)} elapsed, {eta}")

    def update(self, ok: bool, note: str = ""):
        if ok:
            self.done += 1
        else:
            self.failed += 1
        if self.quiet:
            return
        if note:
            self.stream.write(("\r\033[K" if self.tty else "") + note + "\n")
        self.stream.write(("\r\033[K" + self.line()) if self.tty else self.line() + "\n")
        self.stream.flush()

    def note(self, text: str):
        if not self.quiet:
            self.stream.write(text + "\n")
            self.stream.flush()

    def start(self):
        if not self.quiet:
            self.stream.write(self.line() + ("" if self.tty else "\n"))
            self.stream.flush()

    def close(self):
        if not self.quiet and self.tty:
            self.stream.write("\n")
            self.stream.flush()


def _clock(seconds: float) -> str:
    seconds = int(round(seconds))
    return f"{seconds // 60}m{seconds % 60:02d}s" if seconds >= 60 else f"{seconds}s"


@dataclasses.dataclass
class SweepResult:
    out: Path
    entries: list[dict]

    @property
    def failures(self) -> list[dict]:
        return [e for e in self.entries if e["status"] != "ok"]


def _entry(scene: Scene, k: str, rec: record.RunRecord | None, state: str,
           worker: str | None = None) -> dict:
    return {"key": k, "inputs": scene.inputs(), "status": rec.status if rec else state,
            "source": state, "worker": worker, "error": rec.message if rec else None,
            "seconds": rec.timings.get("total_s") if rec else None,
            "exponents": rec.exponents if rec else None,
            "crosscheck": rec.crosscheck if rec else None}


def _write_index(out: Path, scenes, keys, entries):
    """sweep.json and sweep.csv: this sweep's scenes, and the finished scenes of
    other sweeps into the same folder (the index is the folder's, under a lock)."""
    with store.locked(out / INDEX_LOCK):
        rows = [entries.get(k) or _entry(s, k, None, "pending") for s, k in zip(scenes, keys)]
        ours = set(keys)
        try:
            earlier = json.loads((out / INDEX_JSON).read_text()).get("scenes", [])
        except (OSError, ValueError):
            earlier = []
        # other sweeps' scenes by their records (verify checks their files)
        rows += [r for r in earlier if r.get("key") not in ours and r.get("status") == "ok"
                 and finished(out / "scenes" / r["key"], check=False) is not None]
        rows = list({r["key"]: r for r in rows}.values())
        store.write_json(out / INDEX_JSON, {"cache_version": CACHE_VERSION, "scenes": rows})
        inputs = [r["inputs"] for r in rows]
        varying = [f for f in inputs[0] if len({json.dumps(i.get(f)) for i in inputs}) > 1]
        stats = ("", "_stderr", "_systematic")
        table = []
        for r in rows:
            row = {"key": r["key"], "status": r["status"], **{f: r["inputs"].get(f) for f in varying}}
            for q in QUANTITIES:
                f = (r.get("exponents") or {}).get(q) or {}
                for suffix, name in zip(stats, ("exponent", "stderr", "systematic")):
                    value = f.get(name)
                    row[q + suffix] = math.nan if value is None else value
            table.append(row)
        store.write_csv(out / INDEX_CSV, table,
                        ["key", "status", *varying, *(q + s for q in QUANTITIES for s in stats)])


def _cost(s: Scene) -> int:
    """A scene's work, in atom-steps of its plan (the Dask priority of its task)."""
    pl = make_plan(s)
    return int(pl.grains * pl.steps)


def _label(s: Scene) -> str:
    inputs = s.inputs()
    label = ", ".join(f"{f}={inputs[f]:g}" for f in ("p", "v_impulse") if inputs[f] is not None)
    return label + f", grains={inputs['grains'] if inputs['grains'] is not None else 'auto'}"


def run(scenes: list[Scene], out, jobs: int | None = None, quiet: bool = False,
        stream=sys.stderr, scheduler: str | None = None, cluster: dict | None = None) -> SweepResult:
    """Run every scene not yet stored under ``out`` on Dask (``jobs.cluster``):
    the local cluster by default (``jobs`` scene slots, the usable cores
    otherwise), a running ``scheduler``, or batch-job workers (``cluster``)."""
    from distributed import as_completed
    from distributed.scheduler import KilledWorker
    from . import cluster as engines
    out = store.check_writable(out, index=INDEX_JSON)
    keys = [key(s) for s in scenes]     # plans every scene: bad input is refused before any runs
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    for k in dict.fromkeys(keys):            # what killed attempts left (never a live one's)
        store.recover(out / "scenes" / k)
    entries = {}
    todo = []
    damaged = {}
    for s, k in zip(scenes, keys):
        rec, why = stored(out / "scenes" / k)
        if rec is not None:
            entries[k] = _entry(s, k, rec, "cached")
        elif k not in {t[1] for t in todo}:
            todo.append((s, k))
            if why is not None:
                damaged[k] = (s, why)
    progress = Progress(len(set(keys)), len(entries), stream=stream, quiet=quiet)
    _write_index(out, scenes, keys, entries)
    for k, (s, why) in damaged.items():
        progress.note(f"recomputing scene {k} ({_label(s)}): {why}")
    progress.start()
    if not todo:
        progress.close()
        return SweepResult(out, [entries[k] for k in dict.fromkeys(keys)])
    slots = min(jobs or engines.usable_cores(), len(todo))
    try:
        with engines.connect(jobs=slots, scheduler=scheduler, cluster=cluster) as client:
            link = engines.dashboard(client)
            if link and not quiet:
                progress.note(f"Dask dashboard: {link}")
            # the costliest scenes first, so that the last ones to finish are short
            # the folder is part of the task's name: on a shared scheduler two sweeps
            # into different folders never share a task
            tag = hashlib.sha256(str(out).encode()).hexdigest()[:8]
            futures = {client.submit(_run_one, s, out / "scenes" / k, key=f"scene-{k}-{tag}",
                                     pure=False, priority=_cost(s)): (s, k) for s, k in todo}
            try:
                for fut in as_completed(futures):
                    s, k = futures[fut]
                    worker = None
                    try:
                        rec, state, worker = fut.result()
                    except KilledWorker as exc:
                        rec, state = failed(s, f"its worker died {engines.RETRIES + 1} times: "
                                               f"{exc}"), "computed"
                    except Exception as exc:   # the task could not run at all
                        rec, state = failed(s, f"{type(exc).__name__}: {exc}"), "computed"
                    entries[k] = _entry(s, k, rec, state, worker)
                    _write_index(out, scenes, keys, entries)
                    progress.update(rec.ok, "" if rec.ok else f"failed: {_label(s)}: {rec.message}")
            except BaseException:
                client.cancel(list(futures), force=True)
                raise
    finally:
        progress.close()
    return SweepResult(out, [entries[k] for k in dict.fromkeys(keys)])
