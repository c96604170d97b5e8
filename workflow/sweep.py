"""Sweeps: a grid of scenes through the same pipeline, in parallel, resumable.

Each scene is stored under ``OUT/scenes/<key>``, the key a hash of its inputs,
of what the scene derives from them (table, step, probes, run length: a change
in how a scene plans its run makes a new key) and of ``CACHE_VERSION``, raised
whenever the analysis of a run changes meaning.
A scene folder is published only when complete (see ``store``), so an
interrupted sweep keeps every finished scene and a rerun of the same command
computes only what is missing; a scene that failed is retried. ``OUT/sweep.json``
and ``OUT/sweep.csv`` index every scene of the grid with its status, rewritten
atomically after each one finishes. One sweep at a time per folder: a sweep
clears the staging folders an interrupted one left behind.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import dataclasses
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np

from . import store
from .errors import CrossCheckError, InputError
from .scene import Scene

CACHE_VERSION = 3
INDEX_JSON = "sweep.json"
INDEX_CSV = "sweep.csv"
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
    """A short, stable name for a scene: the hash of its inputs and derived plan."""
    text = store.json_text({"cache": CACHE_VERSION, "inputs": scene.inputs(),
                            "derived": scene.derived()})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _finished(folder: Path) -> dict | None:
    """The stored summary of a complete, passing scene, or None."""
    try:
        doc = json.loads((folder / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return doc if doc.get("status") == "ok" else None


def _die_with_parent():
    """Workers end when the sweep does, even when it is killed (Linux)."""
    try:
        ctypes.CDLL("libc.so.6").prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _run_one(scene: Scene, folder: Path) -> dict:
    """Run one scene in a worker; report, never raise."""
    from . import pipeline
    t0 = time.perf_counter()
    try:
        result = pipeline.run_scene(scene, folder, keep_dumps=False)
        summary, status, error = result.summary, "ok", None
    except CrossCheckError as exc:
        summary, status, error = getattr(exc, "result", None), "failed", str(exc)
        summary = summary.summary if summary is not None else None
    except Exception as exc:   # anything else: this scene fails, the sweep goes on
        summary, status, error = None, "failed", f"{type(exc).__name__}: {exc}"
    doc = {"status": status, "error": error, "seconds": time.perf_counter() - t0,
           "summary": summary}
    if folder.exists():   # beside the run's own files, once the run is published
        store.write_json(folder / "summary.json", doc)
    return doc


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
    def failed(self) -> list[dict]:
        return [e for e in self.entries if e["status"] != "ok"]


def _entry(scene: Scene, k: str, doc: dict | None, state: str) -> dict:
    summary = (doc or {}).get("summary") or {}
    return {"key": k, "inputs": scene.inputs(), "status": (doc or {}).get("status", state),
            "source": state, "error": (doc or {}).get("error"),
            "seconds": (doc or {}).get("seconds"),
            "exponents": summary.get("exponents"), "crosscheck": summary.get("crosscheck")}


def _write_index(out: Path, scenes, keys, entries):
    rows = [entries.get(k) or _entry(s, k, None, "pending") for s, k in zip(scenes, keys)]
    store.write_json(out / INDEX_JSON, {"cache_version": CACHE_VERSION, "scenes": rows})
    varying = [f for f in scenes[0].inputs() if len({json.dumps(s.inputs()[f]) for s in scenes}) > 1]
    stats = ("", "_stderr", "_systematic")
    table = []
    for r in rows:
        row = {"key": r["key"], "status": r["status"], **{f: r["inputs"][f] for f in varying}}
        for q in QUANTITIES:
            f = (r.get("exponents") or {}).get(q) or {}
            for suffix, name in zip(stats, ("exponent", "stderr", "systematic")):
                value = f.get(name)
                row[q + suffix] = math.nan if value is None else value
        table.append(row)
    store.write_csv(out / INDEX_CSV, table,
                    ["key", "status", *varying, *(q + s for q in QUANTITIES for s in stats)])


def run(scenes: list[Scene], out, jobs: int | None = None, quiet: bool = False,
        stream=sys.stderr) -> SweepResult:
    """Run every scene not yet stored under ``out``; ``jobs`` workers (all cores by default)."""
    out = store.check_writable(out, index=INDEX_JSON)
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    for stale in (out / "scenes").glob(".*"):   # staging left by a killed sweep (one per folder)
        shutil.rmtree(stale, ignore_errors=True)
    keys = [key(s) for s in scenes]
    entries = {}
    todo = []
    for s, k in zip(scenes, keys):
        doc = _finished(out / "scenes" / k)
        if doc is not None:
            entries[k] = _entry(s, k, doc, "cached")
        elif k not in {t[1] for t in todo}:
            todo.append((s, k))
    progress = Progress(len(set(keys)), len(entries), stream=stream, quiet=quiet)
    _write_index(out, scenes, keys, entries)
    progress.start()
    jobs = jobs or os.cpu_count() or 1
    ctx = multiprocessing.get_context("fork")
    pool = cf.ProcessPoolExecutor(max_workers=max(1, min(jobs, len(todo) or 1)), mp_context=ctx,
                                  initializer=_die_with_parent)
    try:
        futures = {pool.submit(_run_one, s, out / "scenes" / k): (s, k) for s, k in todo}
        for fut in cf.as_completed(futures):
            s, k = futures[fut]
            try:
                doc = fut.result()
            except cf.process.BrokenProcessPool as exc:
                doc = {"status": "failed", "error": f"worker died: {exc}", "seconds": None}
            entries[k] = _entry(s, k, doc, "computed")
            _write_index(out, scenes, keys, entries)
            label = ", ".join(f"{f}={s.inputs()[f]:g}" for f in ("p", "v_impulse", "grains"))
            progress.update(doc["status"] == "ok",
                            "" if doc["status"] == "ok" else f"failed: {label}: {doc['error']}")
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    finally:
        progress.close()
    pool.shutdown()
    return SweepResult(out, [entries[k] for k in dict.fromkeys(keys)])
