"""The study's scenes computed and stored: each one's folder, its cost, and
the task runner's job (``tasks``) that computes the missing ones.

A reference scene integrates with the window and keeps only its
measurements (``peaks.csv``, ``widths.csv``, ``definitions.csv``, its record);
a LAMMPS scene is ``run.run`` (both engines, the cross-check), nested as
``lammps/`` (or ``lammps.failed/``), measured again here on the same probes.
Each is stored under ``out/scenes/<key>``, built in a staging folder and
published whole; a rerun reuses every stored scene whose files match its
manifest.
"""

from __future__ import annotations

import dataclasses
import heapq
import sys
import time
from pathlib import Path

import numpy as np

from .study import (CACHE_VERSION, INDEX, Study, key,
                    scene_plan)
from .. import costs, run as one_run, tasks
from ... import record, store
from ...analysis import definitions, fits, observables, series
from ...engines import registry
from ...engines.trajectory import Trajectory
from ...model import theory
from ...model.layout import layout
from ...model.plan import Plan
from ...model.scene import Scene

FILES = {"peaks": "peaks.csv", "widths": "widths.csv", "definitions": "definitions.csv",
         "record": record.FILE}
KEPT = ("ok", "crosscheck_failed")   # a LAMMPS scene that cannot resolve the signal is a result


def load_record(folder: Path) -> tuple[record.RunRecord | None, str | None]:
    """A stored scene's record (LAMMPS's failed cross-check included) if its
    files are all there; else None and why."""
    try:
        rec = record.RunRecord.load(folder, probes=False)
    except (OSError, ValueError, KeyError, TypeError):
        return None, "its record does not read"
    if rec.status not in KEPT:
        return None, f"it ended {rec.status}"
    missing = [f for f in FILES.values() if not (folder / f).exists()]
    return (None, f"it lacks {missing[0]}") if missing else (rec, None)


def stored(folder: Path) -> record.RunRecord | None:
    """The record of a complete scene folder whose files match its manifest."""
    rec, _ = load_record(folder) if folder.exists() else (None, None)
    return rec if rec is not None and store.intact(folder) else None


def _measure(pl: Plan, tmp: Path, traj) -> dict:
    """peaks.csv, widths.csv, definitions.csv of a trajectory; the fitted exponents."""
    v0 = pl.statics.velocity
    peaks = observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement, v0)
    peaks = observables.with_widths(peaks, *observables.snapshot_widths(traj.snapshot_velocity, v0))
    store.write_csv(tmp / FILES["peaks"], peaks.rows(), observables.COLUMNS)
    store.write_csv(tmp / FILES["widths"], [{"depth": d, "width": w} for d, w in
                                            zip(peaks.width_depth, peaks.width_grains)],
                    ["depth", "width"])
    defs = definitions.measure(traj.velocity, traj.displacement, traj.force, v0)
    store.write_csv(tmp / FILES["definitions"],
                    [{"grain": int(g), **{k: defs[k][j] for k in definitions.NAMES}}
                     for j, g in enumerate(traj.grain)], ["grain", *definitions.NAMES])
    fitted = fits.fit_peaks(peaks, pl)
    return {q: None if f is None else {k: f[k] for k in ("exponent", "stderr", "systematic",
                                                          "fit_range")}
            for q, f in fitted.items()}


def _trajectory(folder: Path) -> Trajectory:
    """A run folder's probes and snapshots, as its files hold them."""
    with np.load(folder / "probes.npz") as z, np.load(folder / "snapshots.npz") as s:
        return Trajectory(time=z["time"], grain=z["grain"], velocity=z["velocity"],
                          displacement=z["displacement"],
                          force=z["force"] if "force" in z.files else None,
                          snapshot_time=s["time"], snapshot_velocity=s["velocity"])


class _NotPublished(Exception):
    """A scene that ended without a result (its staging folder is dropped)."""


def compute(scene: Scene, per_decade: int, folder: Path) -> record.RunRecord:
    """Run one scene into ``folder`` and publish it; its record (raises if it
    ended without a result)."""
    t0 = time.perf_counter()
    pl = scene_plan(scene, per_decade)
    with store.staging(folder) as tmp:
        if scene.engine == "lammps":
            rec = one_run.run(pl, tmp / "lammps", keep_dumps=False, concurrent=False)
            if rec.status not in KEPT:
                raise _NotPublished(f"{rec.status}: {rec.message}")
            exponents = _measure(pl, tmp, _trajectory(rec.out))
            rec = dataclasses.replace(rec, out=folder, exponents=exponents, probes=None, files={
                **FILES, **{f"lammps_{k}": f"lammps/{v}" for k, v in rec.files.items()}})
        else:
            res = registry.reference().run(pl, window=True)
            exponents = _measure(pl, tmp, res.trajectory)
            rec = record.RunRecord(
                status="ok", out=folder, inputs=scene.inputs(),
                derived=record.derived(pl, layout(pl)), exponents=exponents,
                theory_weak=theory.weak_exponents(scene.p),
                crosscheck={"status": "not run", "max_rel_velocity_diff": None,
                            "reason": "engine is the reference integrator"},
                timings={"reference_s": res.wall_s, "total_s": time.perf_counter() - t0,
                         "atom_steps": res.atom_steps,
                         "peak_memory_mb": record.peak_memory_mb()},
                files=dict(FILES))       # relative to the folder, as every record's
        rec.write(tmp)
        store.publish(tmp, folder)
    return rec


def _entry(k: str, rec: record.RunRecord, source: str) -> dict:
    return {"key": k, "status": rec.status, "source": source, "message": rec.message,
            "inputs": rec.inputs, "seconds": rec.timings.get("total_s"),
            "crosscheck": rec.crosscheck}


class AsymptoticsJob(tasks.Job):
    """The study's scenes for the runner; its index is ``index.json``."""

    name = "asymptotics"

    def __init__(self, per_decade: int):
        self.per_decade = per_decade

    def load(self, task, folder, source):
        rec, why = load_record(folder)
        return (None, why) if rec is None else (_entry(task.key, rec, source), None)

    def compute(self, task, folder, upcoming=None):
        t0 = time.perf_counter()
        try:
            return _entry(task.key, compute(task.payload, self.per_decade, folder), "computed")
        except Exception as exc:   # this scene fails, the study goes on
            return {**self.failed(task, f"{type(exc).__name__}: {exc}"),
                    "seconds": time.perf_counter() - t0}

    def failed(self, task, message):
        return {"key": task.key, "status": "failed", "source": "computed", "message": message,
                "inputs": task.payload.inputs(), "seconds": None}

    def write_index(self, out, tasks_, entries):
        rows = [entries.get(t.key) or {"key": t.key, "status": "pending",
                                       "inputs": t.payload.inputs()} for t in tasks_]
        store.write_json(out / INDEX, {"cache_version": CACHE_VERSION, "scenes": rows})

    def ok(self, entry):
        return entry["status"] != "failed"

    def note(self, task, entry):
        return f"{entry['status']}: {task.label}" + (
            f": {entry['message']}" if entry.get("message") else "")


def cost(scene: Scene, per_decade: int) -> dict:
    """A scene's work in atom-steps (``costs.atom_steps``)."""
    return costs.atom_steps(scene_plan(scene, per_decade))


def estimate(study: Study, cores: int | None = None) -> dict:
    """Predicted wall time of the whole study on ``cores`` (default: the cores this
    process may use; the costliest scenes first, each to the core free first), at
    this machine's measured throughputs (``jobs.rates``) of the compiled reference
    and of NumPy's."""
    from .. import cluster, rates
    cores = cluster.usable_cores() if cores is None else int(cores)
    costs = [cost(s, study.per_decade) for s in study.scenes()]
    fast, numpy_rate = rates.rate("reference"), rates.rate("numpy")
    lammps = rates.rate("lammps") if any(c["lammps"] for c in costs) else None
    out = {"cores": cores, "rates": {"reference_fast": fast, "reference_numpy": numpy_rate,
                                     "lammps": lammps}}
    for name, rate in (("fast", fast), ("numpy", numpy_rate)):
        seconds = sorted((c["reference"] / rate + (c["lammps"] / lammps if c["lammps"] else 0.0)
                          for c in costs),
                         reverse=True)
        free = [0.0] * cores
        for s in seconds:
            heapq.heapreplace(free, free[0] + s)
        out[f"wall_s_{name}"] = max(free)
        out[f"core_s_{name}"] = sum(seconds)
    out["atom_steps_reference"] = sum(c["reference"] for c in costs)
    out["atom_steps_lammps"] = sum(c["lammps"] for c in costs)
    return out


def run_scenes(study: Study, out: Path, jobs=None, scheduler=None, cluster=None,
               quiet=False, stream=sys.stderr) -> list[dict]:
    """Every scene of the study not yet stored under ``out/scenes`` (``tasks.run``)."""
    todo = []
    for s in study.scenes():
        label = f"p={s.p:g}, v_i={s.v_impulse:g}, {s.grains} grains, {s.engine}"
        pl = scene_plan(s, study.per_decade)
        todo.append(tasks.Task(key(pl), label, costs.seconds(pl), s))
    entries = tasks.run(AsymptoticsJob(study.per_decade), todo, out, jobs=jobs,
                        scheduler=scheduler, cluster_spec=cluster, quiet=quiet, stream=stream)
    return [entries.get(t.key) or {"key": t.key, "status": "pending"} for t in todo]


# -- reading the stored scenes ---------------------------------------------------------

@dataclasses.dataclass
class Chain:
    """One stored scene's measurements, by probe (and by snapshot for widths)."""

    scene: Scene
    record: record.RunRecord
    peaks: dict
    widths: dict
    definitions: dict

    def series(self, quantity: str) -> tuple[np.ndarray, np.ndarray]:
        """(depth, values) of a quantity (``velocity2``: the second-leading
        velocity peak); the width on the snapshots' lobes."""
        if quantity == "width":
            return self.widths["depth"], self.widths["width"]
        col = "v_peak2" if quantity == "velocity2" else series.COLUMNS[quantity]
        h, y = self.peaks["depth"], self.peaks[col]
        if quantity == "speed":   # the deepest probe's speed is a one-sided difference
            measured = np.flatnonzero(np.isfinite(y))
            if len(measured):
                y = y.copy()
                y[measured[-1]] = np.nan
        return h, y

    def definition(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        return self.definitions["grain"], self.definitions[name]


def load(study: Study, out: Path) -> dict[tuple, Chain]:
    """Stored scenes by (engine, p, v_impulse, grains)."""
    found = {}
    for s in study.scenes():
        folder = out / tasks.SCENES / key(scene_plan(s, study.per_decade))
        rec = stored(folder)
        if rec is None:
            continue
        widths = store.read_csv(folder / FILES["widths"])
        found[(s.engine, s.p, s.v_impulse, s.grains)] = Chain(
            s, rec, store.read_csv(folder / FILES["peaks"]),
            widths if widths else {"depth": np.zeros(0), "width": np.zeros(0)},
            store.read_csv(folder / FILES["definitions"]))
    return found
