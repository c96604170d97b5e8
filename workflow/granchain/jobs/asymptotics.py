"""Beyond the paper's depth: local exponents down long chains, the leading front,
the fit range and the definition of the displacement peak.

``run(out)`` integrates one long chain per (p, v_i) with the reference
(windowed: only the grains the signal can have reached), for p = 1.2, 1.5, 2
at v_i = 1e-3 and at the much weaker 1e-5, and a few shorter chains in LAMMPS
(cross-checked against the reference) where LAMMPS can resolve the signal. Its
probes are log-spaced from grain 1 to the deepest measured grain,
``Study.per_decade`` per decade, and its snapshots likewise from grain 10, so
that every decade of depth has enough points for a local exponent
(``analysis.local``). From the stored scenes it writes into ``out``:

- ``local_exponents.csv``: ``p, v_impulse, quantity, depth, local_exponent,
  stderr`` of every long chain (depth in grains);
- ``fit_ranges.csv``: every fit range of the p = 3/2, v_i = 1e-3 chain, each
  exponent and whether it reproduces the paper's number;
- ``definitions.csv``: the displacement exponent under each definition of the
  peak (``analysis.definitions``) over the paper's range and deeper;
- ``front.csv``: the Airy front's parameter-free predictions against the data;
- ``lammps.csv``: the LAMMPS scenes' cross-checks and exponents;
- ``summary.json``, figures (PNG) and ``README.md``, whose text states what
  was computed (the reasoning is in docs/asymptotics.md).

Each scene is stored under ``out/scenes/<key>`` (its inputs and plan hashed,
like a sweep's), built in a staging folder and published whole, and claimed
while it is computed; a rerun reuses every stored scene and computes only what
is missing. Scenes run on the Dask cluster of ``jobs.cluster``.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import heapq
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from . import paper, sweep
from .. import plots, record, store
from ..analysis import definitions, fits, local, observables
from ..engines import deck
from ..model import theory
from ..model.plan import REFLECTION_GUARD, Plan, plan as make_plan
from ..model.scene import MIN_PROBES, Scene

CACHE_VERSION = 1
INDEX = "index.json"
QUANTITIES = fits.QUANTITIES
PAPER = paper.PAPER
MATCH_SIGMAS = 2.0          # a fit "reproduces" a paper number within this many combined errors
MIN_SPAN = 4.0              # fit ranges of the study span at least this factor in depth
SNAPSHOTS_FROM = 10.0       # snapshots start when the leading peak is this deep
# throughputs the time estimate is made with (atom-steps per second per core)
RATE_FAST = 5e8             # the reference once compiled
RATE_NUMPY = 1.1e8          # the reference in NumPy
RATE_LAMMPS = 3.3e7         # LAMMPS, pair table, one core


@dataclasses.dataclass(frozen=True)
class Study:
    """Which scenes the study runs.

    grains: the long chains' length (reference engine, windowed); ps, impulses:
    every combination is one long chain; per_decade: probes (and snapshots) per
    decade of depth; lammps_grains, lammps_ps: chains also run in LAMMPS at
    ``lammps_impulse``, cross-checked against the reference.
    """

    name: str
    grains: int
    ps: tuple = (1.2, 1.5, 2.0)
    impulses: tuple = (1e-3, 1e-5)
    per_decade: int = 16
    lammps_grains: tuple = (3000, 10000)
    lammps_ps: tuple = (1.2, 1.5, 2.0)
    lammps_impulse: float = 1e-3

    def long(self) -> list[Scene]:
        base = Scene(grains=self.grains, engine="reference")
        return [base.replace(p=p, v_impulse=v) for p in self.ps for v in self.impulses]

    def lammps_asked(self) -> list[Scene]:
        return [Scene(grains=n, p=p, v_impulse=self.lammps_impulse, engine="lammps")
                for n in self.lammps_grains if n <= self.grains for p in self.lammps_ps]

    def lammps(self) -> list[Scene]:
        """The LAMMPS scenes whose cross-check can resolve its tolerance: LAMMPS
        runs alongside only where it can resolve the signal."""
        return [s for s in self.lammps_asked() if unresolvable(s, self.per_decade) is None]

    def lammps_refused(self) -> list[tuple[Scene, str]]:
        """The LAMMPS scenes left out, each with the reason (the predicted rounding)."""
        out = []
        for s in self.lammps_asked():
            why = unresolvable(s, self.per_decade)
            if why is not None:
                out.append((s, why))
        return out

    def scenes(self) -> list[Scene]:
        return self.long() + self.lammps()


def unresolvable(scene: Scene, per_decade: int) -> str | None:
    """Why LAMMPS's cross-check could not resolve ``scene`` (the predicted
    rounding against the tolerance, ``crosscheck.refuse_unresolvable``), or None."""
    from ..analysis import crosscheck
    from ..errors import InputError
    pl = scene_plan(scene, per_decade)
    try:
        crosscheck.refuse_unresolvable(pl, deck.layout(pl))
    except InputError as exc:
        return str(exc).split("; ", 1)[-1]
    return None


FULL = Study("full", grains=100_000)
QUICK = Study("quick", grains=1200, per_decade=12, lammps_grains=(600,), lammps_ps=(1.5,))


def study_for(quick: bool = False, grains: int | None = None) -> Study:
    """The study ``run`` makes; ``grains`` replaces the long chains' length."""
    study = QUICK if quick else FULL
    return study if grains is None else dataclasses.replace(study, grains=int(grains))


def paper_range() -> tuple[float, float]:
    """The fit range of ``results/paper`` (its weak scene, 3000 grains)."""
    return fits.default_range(make_plan(paper.FULL.weak()))


# -- plans with probes over every decade ------------------------------------------

def scene_plan(scene: Scene, per_decade: int) -> Plan:
    """``plan(scene)`` with its probes log-spaced from grain 1 to the deepest
    measured grain, ``per_decade`` per decade, and its snapshots taken when the
    leading peak is at depths log-spaced from ``SNAPSHOTS_FROM`` likewise (the
    plan's own spread them over the last two decades only)."""
    pl = make_plan(scene)
    sc = pl.schedule
    depth = sc.measured_depth
    decades = math.log10(depth)
    n = max(MIN_PROBES, int(round(per_decade * decades)) + 1)
    grains = np.unique(np.round(np.geomspace(1.0, depth, n)).astype(int))
    lo = min(SNAPSHOTS_FROM, depth / 2.0)
    m = max(2, int(round(per_decade * math.log10(depth / lo))) + 1)
    at = np.geomspace(lo, depth, m)
    steps = np.unique(np.clip(np.array(
        [round(min(pl.travel.peak_time(h) / REFLECTION_GUARD, sc.run_time) / pl.dt) for h in at],
        dtype=int), 1, sc.steps))
    frozen = []
    for values in (grains, steps):
        values = np.array(values, dtype=int)
        values.flags.writeable = False
        frozen.append(values)
    return dataclasses.replace(pl, schedule=dataclasses.replace(
        sc, probe_grains=frozen[0], snapshot_steps=frozen[1]))


def key(pl: Plan) -> str:
    """A scene's folder name: the hash of its inputs and of everything its plan
    and deck derive (probes included), and of ``CACHE_VERSION``."""
    text = store.json_text({"cache": CACHE_VERSION, "job": "asymptotics",
                            "inputs": pl.scene.inputs(),
                            "derived": record.derived(pl, deck.layout(pl))})
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# -- one scene ---------------------------------------------------------------------

FILES = {"peaks": "peaks.csv", "widths": "widths.csv", "definitions": "definitions.csv",
         "record": record.FILE}
KEPT = ("ok", "crosscheck_failed")   # a LAMMPS scene that cannot resolve the signal is a result


def stored(folder: Path) -> record.RunRecord | None:
    """The record of a complete scene folder (LAMMPS's failed cross-check included)."""
    try:
        rec = record.RunRecord.load(folder, probes=False)
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if rec.status not in KEPT or not all((folder / f).exists() for f in FILES.values()):
        return None
    if store.check_manifest(folder) != []:       # no manifest, or files that do not match it
        return None
    return rec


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


class _NotPublished(Exception):
    """A scene that ended without a result (its staging folder is dropped)."""


def compute(scene: Scene, per_decade: int, folder: Path) -> dict:
    """Run one scene into ``folder`` (in a worker); report, never raise.

    A reference scene integrates with the window and keeps only its
    measurements; a LAMMPS scene is ``run.run_scene`` (both engines, the
    cross-check), nested as ``lammps/`` (or ``lammps.failed/``), measured again
    here on the same probes."""
    from . import run as one_run
    from ..engines import reference
    t0 = time.perf_counter()
    folder = Path(folder)
    with store.claim(folder):
        if stored(folder) is not None:
            return _entry(folder, "shared")
        pl = scene_plan(scene, per_decade)
        try:
            with store.staging(folder) as tmp:
                if scene.engine == "lammps":
                    rec = one_run.run_scene(pl, tmp / "lammps", keep_dumps=False, concurrent=False)
                    if rec.status not in KEPT:
                        raise _NotPublished(f"{rec.status}: {rec.message}")
                    from ..engines.trajectory import Trajectory
                    with np.load(rec.out / "probes.npz") as z, np.load(rec.out / "snapshots.npz") as s:
                        traj = Trajectory(time=z["time"], grain=z["grain"], velocity=z["velocity"],
                                          displacement=z["displacement"],
                                          force=z["force"] if "force" in z.files else None,
                                          snapshot_time=s["time"], snapshot_velocity=s["velocity"])
                    exponents = _measure(pl, tmp, traj)
                    rec = dataclasses.replace(rec, out=folder, exponents=exponents, probes=None)
                else:
                    res = reference.run(pl, window=True)
                    exponents = _measure(pl, tmp, res.trajectory)
                    total = time.perf_counter() - t0
                    rec = record.RunRecord(
                        status="ok", out=folder, inputs=scene.inputs(),
                        derived=record.derived(pl, deck.layout(pl)), exponents=exponents,
                        theory_weak=theory.weak_exponents(scene.p),
                        crosscheck={"status": "not run", "max_rel_velocity_diff": None,
                                    "reason": "engine is the reference integrator"},
                        timings={"reference_s": res.wall_s, "total_s": total,
                                 "atom_steps": res.atom_steps,
                                 "peak_memory_mb": one_run.peak_memory_mb()},
                        files={k: str(folder / v) for k, v in FILES.items()})
                rec.write(tmp)
                store.publish(tmp, folder)
        except Exception as exc:   # this scene fails, the study goes on
            return {"key": folder.name, "status": "failed", "source": "computed",
                    "message": f"{type(exc).__name__}: {exc}", "inputs": scene.inputs(),
                    "seconds": time.perf_counter() - t0}
    return _entry(folder, "computed")


def _entry(folder: Path, source: str) -> dict:
    rec = stored(folder)
    return {"key": folder.name, "status": rec.status, "source": source, "message": rec.message,
            "inputs": rec.inputs, "seconds": rec.timings.get("total_s"),
            "crosscheck": rec.crosscheck}


# -- the time it takes ---------------------------------------------------------------

def cost(scene: Scene, per_decade: int) -> dict:
    """A scene's work in atom-steps: the windowed reference's alone, or, for a
    LAMMPS scene, LAMMPS's and the reference's on the deck's window blocks."""
    from ..model import window
    pl = scene_plan(scene, per_decade)
    if scene.engine == "lammps":
        both = window.atom_steps(window.blocks(pl))
        return {"reference": both, "lammps": both}
    return {"reference": window.atom_steps(window.blocks(pl, window.REFERENCE_EVERY)),
            "lammps": 0}


def estimate(study: Study, cores: int = 2) -> dict:
    """Predicted wall time of the whole study on ``cores`` (the costliest scenes
    first, each to the core free first), at the compiled reference's and at
    NumPy's throughput."""
    costs = [cost(s, study.per_decade) for s in study.scenes()]
    out = {"cores": cores, "rates": {"reference_fast": RATE_FAST, "reference_numpy": RATE_NUMPY,
                                     "lammps": RATE_LAMMPS}}
    for name, rate in (("fast", RATE_FAST), ("numpy", RATE_NUMPY)):
        seconds = sorted((c["reference"] / rate + c["lammps"] / RATE_LAMMPS for c in costs),
                         reverse=True)
        free = [0.0] * cores
        for s in seconds:
            heapq.heapreplace(free, free[0] + s)
        out[f"wall_s_{name}"] = max(free)
        out[f"core_s_{name}"] = sum(seconds)
    out["atom_steps_reference"] = sum(c["reference"] for c in costs)
    out["atom_steps_lammps"] = sum(c["lammps"] for c in costs)
    return out


# -- running the scenes -----------------------------------------------------------

def run_scenes(study: Study, out: Path, jobs=None, scheduler=None, cluster=None,
               quiet=False, stream=sys.stderr) -> list[dict]:
    """Every scene of the study not yet stored under ``out/scenes``, on Dask."""
    from distributed import as_completed
    from . import cluster as engines
    scenes = study.scenes()
    keys = [key(scene_plan(s, study.per_decade)) for s in scenes]
    (out / "scenes").mkdir(parents=True, exist_ok=True)
    entries, todo = {}, []
    damaged = []
    for s, k in zip(scenes, keys):
        store.recover(out / "scenes" / k)
        if stored(out / "scenes" / k) is not None:
            entries[k] = _entry(out / "scenes" / k, "cached")
        else:
            todo.append((s, k))
            if (out / "scenes" / k).exists():
                damaged.append(k)
    progress = sweep.Progress(len(keys), len(entries), stream=stream, quiet=quiet)
    for k in damaged:
        progress.note(f"recomputing scene {k}: its files are incomplete, failed, or do not "
                      "match its manifest")
    progress.start()
    try:
        if todo:
            with engines.connect(jobs=min(jobs or engines.usable_cores(), len(todo)),
                                 scheduler=scheduler, cluster=cluster) as client:
                tag = hashlib.sha256(str(out).encode()).hexdigest()[:8]
                futures = {client.submit(compute, s, study.per_decade, out / "scenes" / k,
                                         key=f"asymptotics-{k}-{tag}", pure=False,
                                         priority=sum(cost(s, study.per_decade).values())): (s, k)
                           for s, k in todo}
                try:
                    for fut in as_completed(futures):
                        s, k = futures[fut]
                        try:
                            entry = fut.result()
                        except Exception as exc:   # the task could not run at all
                            entry = {"key": k, "status": "failed", "source": "computed",
                                     "message": f"{type(exc).__name__}: {exc}",
                                     "inputs": s.inputs(), "seconds": None}
                        entries[k] = entry
                        _write_index(out, scenes, keys, entries)
                        label = (f"p={s.p:g}, v_i={s.v_impulse:g}, {s.grains} grains, "
                                 f"{s.engine}")
                        progress.update(entry["status"] != "failed",
                                        f"{entry['status']}: {label}" + (
                                            f": {entry['message']}" if entry.get("message") else ""))
                except BaseException:
                    client.cancel(list(futures), force=True)
                    raise
    finally:
        progress.close()
    _write_index(out, scenes, keys, entries)
    return [entries.get(k) or {"key": k, "status": "pending"} for k in keys]


def _write_index(out: Path, scenes, keys, entries):
    rows = [entries.get(k) or {"key": k, "status": "pending", "inputs": s.inputs()}
            for s, k in zip(scenes, keys)]
    store.write_json(out / INDEX, {"cache_version": CACHE_VERSION, "scenes": rows})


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
        if quantity == "width":
            return self.widths["depth"], self.widths["width"]
        col = {"velocity": "v_peak", "displacement": "a_peak", "speed": "speed",
               "rise_time": "rise_time", "velocity2": "v_peak2"}[quantity]
        h, y = self.peaks["depth"], self.peaks[col]
        if quantity == "speed":   # the deepest probe's speed is a one-sided difference
            measured = np.flatnonzero(np.isfinite(y))
            if len(measured):
                y = y.copy()
                y[measured[-1]] = np.nan
        return h, y

    def definition(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        return self.definitions["grain"], self.definitions[name]


def _columns(path: Path) -> dict[str, np.ndarray]:
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    names = rows[0].keys() if rows else []
    return {c: np.array([float(r[c]) if r[c] else np.nan for r in rows]) for c in names}


def load(study: Study, out: Path) -> dict[tuple, Chain]:
    """Stored scenes by (engine, p, v_impulse, grains)."""
    found = {}
    for s in study.scenes():
        folder = out / "scenes" / key(scene_plan(s, study.per_decade))
        rec = stored(folder)
        if rec is None:
            continue
        widths = _columns(folder / FILES["widths"])
        found[(s.engine, s.p, s.v_impulse, s.grains)] = Chain(
            s, rec, _columns(folder / FILES["peaks"]),
            widths if widths else {"depth": np.zeros(0), "width": np.zeros(0)},
            _columns(folder / FILES["definitions"]))
    return found


# -- the analysis ---------------------------------------------------------------------

def local_rows(chains: dict) -> list[dict]:
    """``local_exponents.csv``: every long chain, every quantity, every depth."""
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        for q in QUANTITIES:
            d, a, e = local.local_exponents(*ch.series(q))
            rows += [{"p": p, "v_impulse": v, "quantity": q, "depth": float(x),
                      "local_exponent": float(y), "stderr": float(z)} for x, y, z in zip(d, a, e)]
    return rows


FRONT_POINTS_PER_DECADE = 40   # the front's curve is sampled this densely for its local exponent


@functools.lru_cache(maxsize=64)
def _front_local_curve(scene: Scene, quantity: str, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    st = make_plan(scene).statics
    curves = theory.front_curves(st.overlaps, st.eta, st.mass, scene.p, sigma)
    n = len(curves["h"])
    grains = np.unique(np.round(np.geomspace(2, n - 1, int(FRONT_POINTS_PER_DECADE
                                                           * math.log10(n / 2)) + 2)).astype(int))
    d, a, _ = local.local_exponents(curves["h"][grains - 1], curves[quantity][grains - 1])
    return d, a


def front_local(scene: Scene, depth: np.ndarray, quantity: str,
                continuum_source: bool = False) -> np.ndarray:
    """The Airy front's local exponent of ``quantity`` at ``depth``: the same
    window as the data's, on the front's curve (``theory.front_curves``), for
    a flat source or the continuum's (``theory.continuum_source_power``)."""
    sigma = theory.continuum_source_power(scene.p) if continuum_source else 0.0
    d, a = _front_local_curve(scene, quantity, sigma)
    return np.interp(np.log(np.asarray(depth, float)), np.log(d), a, left=np.nan, right=np.nan)


def _at(depths, values, errs, target):
    """The value (and error) at the depth nearest ``target`` in log, if within a factor 1.3."""
    if len(depths) == 0:
        return math.nan, math.nan, math.nan
    i = int(np.argmin(np.abs(np.log(depths) - math.log(target))))
    if abs(math.log(depths[i] / target)) > math.log(1.3):
        return math.nan, math.nan, math.nan
    return float(depths[i]), float(values[i]), float(errs[i])


def decade_depths(grains: int) -> list[float]:
    top = grains * 0.8
    out = [x for x in (10, 30, 100, 300, 1000, 3000, 10000, 30000) if x <= top / 1.5]
    return out


def local_table(chains: dict, study: Study) -> list[dict]:
    """Local exponents at round depths, beside the saddle-point theory (Sec. III)
    and the Airy front."""
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        th = theory.weak_exponents(p)
        for q in QUANTITIES:
            d, a, e = local.local_exponents(*ch.series(q))
            for target in decade_depths(n):
                depth, val, err = _at(d, a, e, target)
                if not np.isfinite(val):
                    continue
                rows.append(_theories(ch.scene, q, depth, val, err, th))
            if len(a):   # the deepest estimate
                rows.append({**_theories(ch.scene, q, float(d[-1]), float(a[-1]), float(e[-1]), th),
                             "deepest": True})
    return rows


def _theories(scene, q, depth, val, err, th) -> dict:
    at = np.array([depth])
    return {"p": scene.p, "v_impulse": scene.v_impulse, "quantity": q, "depth": depth,
            "local_exponent": val, "stderr": err, "saddle_theory": th[q],
            "front_theory": float(front_local(scene, at, q)[0]),
            "front_source_theory": float(front_local(scene, at, q, continuum_source=True)[0])}


THEORIES = {"saddle_theory": "Sec. III", "front_theory": "the Airy front",
            "front_source_theory": "the Airy front with the continuum's source"}


def limit_rows(chains: dict) -> list[dict]:
    """Every long chain's local exponents extrapolated to infinite depth
    (``local.deep_limit``), beside Sec. III and the Airy front's two deep limits."""
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        flat = theory.front_exponents(p)
        source = theory.front_exponents(p, theory.continuum_source_power(p))
        for q in QUANTITIES:
            d, a, e = local.local_exponents(*ch.series(q))
            if not len(a):
                continue
            lim = local.deep_limit(d, a)
            rows.append({"p": p, "v_impulse": v, "quantity": q, "deepest_depth": float(d[-1]),
                         "deepest": float(a[-1]), **lim,
                         "saddle_theory": theory.weak_exponents(p)[q], "front_flat": flat[q],
                         "front_source": source[q]})
    return rows


LIMIT_COLUMNS = ["p", "v_impulse", "quantity", "deepest_depth", "deepest", "limit", "stderr",
                 "systematic", "lam", "points", "from_depth", "saddle_theory", "front_flat",
                 "front_source"]


def limit_statements(rows: list[dict], study: Study) -> list[str]:
    out = []
    for r in rows:
        if r["v_impulse"] != max(study.impulses) or not np.isfinite(r["limit"]):
            continue
        err = (r["stderr"] or 0.0) + (r["systematic"] if np.isfinite(r["systematic"]) else 0.0)
        near = [name for key, name in (("saddle_theory", "Sec. III"),
                                       ("front_source", "the Airy front with the continuum's source"))
                if abs(r["limit"] - r[key]) <= 2 * err]
        gaps = {name: r["limit"] - r[key] for key, name in (
            ("saddle_theory", "Sec. III"), ("front_source", "the continuum's source"))}
        out.append(f"- p = {r['p']:g}, {r['quantity']}: limit {r['limit']:+.4f} ± {err:.4f} "
                   f"(h^-{r['lam']:.2f} approach, fitted from h = {r['from_depth']:.0f}); "
                   + ", ".join(f"{g:+.4f} from {k}" for k, g in gaps.items()) + "; "
                   + (f"within 2 errors of {' and '.join(near)}." if near
                      else "within 2 errors of neither."))
    return out


def nonlinear_rows(chains: dict, study: Study) -> list[dict]:
    """Local exponents at the strong (1e-3) against the weak (1e-5) impulse."""
    rows = []
    strong, weak = max(study.impulses), min(study.impulses)
    for p in study.ps:
        a_ch = chains.get(("reference", p, strong, study.grains))
        b_ch = chains.get(("reference", p, weak, study.grains))
        if a_ch is None or b_ch is None or strong == weak:
            continue
        for q in QUANTITIES:
            da, aa, ea = local.local_exponents(*a_ch.series(q))
            db, ab, eb = local.local_exponents(*b_ch.series(q))
            if len(da) < 2 or len(db) < 2:
                continue
            common = da[(da >= db.min()) & (da <= db.max())]
            diff = aa[(da >= db.min()) & (da <= db.max())] - np.interp(np.log(common), np.log(db), ab)
            for lo in (10.0, 100.0, 1000.0):
                m = common >= lo
                if m.any():
                    k = int(np.argmax(np.abs(diff[m])))
                    rows.append({"p": p, "quantity": q, "from_depth": lo,
                                 "max_abs_difference": float(abs(diff[m][k])),
                                 "at_depth": float(common[m][k]), "points": int(m.sum())})
    return rows


def front_rows(chains: dict) -> list[dict]:
    """The Airy front's parameter-free numbers against every long chain's data:
    where the leading peak sits behind the travel time, in units of s; the rise
    time over s; the second-leading velocity peak over the leading one; the
    leading lobe's width over c s."""
    shape = theory.airy_shape()
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        st = make_plan(ch.scene).statics
        f = theory.front_scales(st.overlaps, st.eta, st.mass, p)
        h = ch.peaks["depth"]
        idx = np.clip(h.astype(int) - 1, 0, len(f["h"]) - 1)
        s, tau = f["s"][idx], f["tau"][idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            lag = (ch.peaks["t_peak"] - tau) / s
            rise = ch.peaks["rise_time"] / s
            ratio = ch.peaks["v_peak2"] / ch.peaks["v_peak"]
        wd, ww = ch.widths["depth"], ch.widths["width"]
        widx = np.clip(np.round(wd).astype(int) - 1, 0, len(f["h"]) - 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            wratio = ww / (f["c"][widx] * f["s"][widx])
        for name, depth, values, predicted in (
                ("peak_lag", h, lag, -shape["first_max"]), ("rise", h, rise, shape["rise"]),
                ("peak_ratio", h, ratio, shape["peak_ratio"]), ("width", wd, wratio, shape["fwhm"])):
            for target in decade_depths(n) + [float(np.nanmax(depth)) if len(depth) else math.nan]:
                ok = np.isfinite(values) & (depth > 1)
                if not ok.any() or not np.isfinite(target):
                    continue
                dd, vv = depth[ok], values[ok]
                i = int(np.argmin(np.abs(np.log(dd) - math.log(target))))
                if abs(math.log(dd[i] / target)) > math.log(1.3):
                    continue
                rows.append({"p": p, "v_impulse": v, "measure": name, "depth": float(dd[i]),
                             "measured": float(vv[i]), "airy": predicted,
                             "ratio": float(vv[i] / predicted)})
    return rows


def _fit_or_nan(h, y, lo, hi):
    f = fits.fit(h, y, lo, hi)
    return (math.nan, math.nan) if f is None else (f["exponent"], f["stderr"])


def _matches(q, b, err) -> bool:
    target, sigma = PAPER[q]
    return bool(np.isfinite(b) and abs(b - target) <= MATCH_SIGMAS * math.hypot(sigma, err or 0.0))


def fit_range_rows(ch: Chain) -> list[dict]:
    """Every fit range [lo, hi] over the chain's probe depths (spanning at least
    MIN_SPAN, from grain 5): the four exponents the paper gives (displacement
    under each definition) and whether each reproduces the paper's number."""
    h = ch.peaks["depth"]
    grid = h[(h >= 5)]
    rows = []
    for lo in grid:
        for hi in grid[grid >= MIN_SPAN * lo]:
            row = {"lo": float(lo), "hi": float(hi)}
            for q in ("velocity", "width", "rise_time", "displacement"):
                b, e = _fit_or_nan(*ch.series(q), lo, hi)
                row[q], row[f"{q}_stderr"], row[f"{q}_match"] = b, e, _matches(q, b, e)
            for name in definitions.NAMES:
                b, e = _fit_or_nan(*ch.definition(name), lo, hi)
                row[f"displacement_{name}"] = b
                row[f"displacement_{name}_match"] = _matches("displacement", b, e)
            three = row["velocity_match"] and row["width_match"] and row["rise_time_match"]
            row["all_four"] = three and row["displacement_match"]
            row["all_four_any_definition"] = three and any(
                row[f"displacement_{n}_match"] for n in definitions.NAMES)
            rows.append(row)
    return rows


FIT_RANGE_COLUMNS = (["lo", "hi"] + [f"{q}{s}" for q in ("velocity", "width", "rise_time", "displacement")
                                     for s in ("", "_stderr", "_match")]
                     + [f"displacement_{n}{s}" for n in definitions.NAMES for s in ("", "_match")]
                     + ["all_four", "all_four_any_definition"])


def definition_rows(chains: dict, study: Study) -> list[dict]:
    """The displacement exponent under each definition of the peak: over the
    paper's range, over depth/24 to the deepest grain, and its drift."""
    lo_p, hi_p = paper_range()
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if p != 1.5:
            continue
        depth = float(np.nanmax(ch.peaks["depth"]))
        deep = (max(10.0, round(depth / 24.0)), depth)
        for name in definitions.NAMES:
            h, y = ch.definition(name)
            row = {"engine": engine, "grains": n, "v_impulse": v, "definition": name}
            for tag, (lo, hi) in (("paper_range", (lo_p, hi_p)), ("deep_range", deep)):
                f = fits.fit(h, y, lo, hi) if hi > lo else None
                row[f"{tag}_exponent"] = math.nan if f is None else f["exponent"]
                row[f"{tag}_stderr"] = math.nan if f is None else f["stderr"]
                row[f"{tag}_systematic"] = math.nan if f is None else f["systematic"]
                row[f"{tag}_drift"] = local.drift(h, y, lo, hi)["drift"]
            row["deep_range"] = f"{deep[0]:.0f}-{deep[1]:.0f}"
            rows.append(row)
    return rows


DEFINITION_COLUMNS = ["engine", "grains", "v_impulse", "definition"] + [
    f"{t}_{k}" for t in ("paper_range", "deep_range") for k in ("exponent", "stderr", "systematic",
                                                                  "drift")] + ["deep_range"]


def offset_rows(ch: Chain) -> list[dict]:
    """The paper's four exponents over its range with depth counted from
    another origin, h + h0 (contacts against grains, a half-grain centre)."""
    lo, hi = paper_range()
    rows = []
    for h0 in (-1.0, -0.5, 0.0, 0.5, 1.0):
        row = {"offset": h0}
        for q in ("velocity", "displacement", "width", "rise_time"):
            h, y = ch.series(q)
            f = fits.fit(np.asarray(h) + h0, y, lo + h0, hi + h0)
            row[q] = math.nan if f is None else f["exponent"]
        rows.append(row)
    return rows


def lammps_rows(chains: dict, study: Study) -> list[dict]:
    """LAMMPS's scenes: the cross-check and the exponents over the paper's range
    beside the long reference chain's over the same range."""
    lo, hi = paper_range()
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "lammps":
            continue
        cc = ch.record.crosscheck
        ref = chains.get(("reference", p, v, study.grains))
        depth = float(np.nanmax(ch.peaks["depth"]))
        top = min(hi, depth)
        row = {"p": p, "v_impulse": v, "grains": n, "status": ch.record.status,
               "max_rel_velocity_diff": cc.get("max_rel_velocity_diff"),
               "tolerance": cc.get("tolerance"), "resolution": cc.get("resolution"),
               "fit_lo": lo, "fit_hi": top}
        for q in ("velocity", "displacement"):
            row[f"{q}_lammps"] = _fit_or_nan(*ch.series(q), lo, top)[0]
            row[f"{q}_reference"] = _fit_or_nan(*ref.series(q), lo, top)[0] if ref else math.nan
        rows.append(row)
    return rows


# -- figures ------------------------------------------------------------------------

FIGURE_FRONT_FROM = 10.0    # the front's curves are drawn from this depth


def fig_local(chains: dict, study: Study, path: Path):
    from matplotlib.ticker import NullFormatter
    axes = plots.grid(2, 3, size=(5.0, 3.6))
    colors = {p: f"C{i}" for i, p in enumerate(study.ps)}
    for ax, q in zip(axes, QUANTITIES):
        for (engine, p, v, n), ch in sorted(chains.items()):
            if engine != "reference":
                continue
            d, a, e = local.local_exponents(*ch.series(q))
            if not len(d):
                continue
            strong = v == max(study.impulses)
            ax.plot(d, a, "-" if strong else "--", color=colors[p], lw=1.0,
                    label=f"p = {p:g}, v_i = {v:g}")
            if strong:
                ax.fill_between(d, a - e, a + e, color=colors[p], alpha=0.2, lw=0)
                ax.axhline(theory.weak_exponents(p)[q], color=colors[p], ls=":", lw=0.9)
                deep = d[d >= FIGURE_FRONT_FROM]   # shallower the front is no description
                ax.plot(deep, front_local(ch.scene, deep, q), "-.", color=colors[p], lw=0.7)
                ax.plot(deep, front_local(ch.scene, deep, q, continuum_source=True),
                        ls=(0, (4, 1, 1, 1, 1, 1)), color=colors[p], lw=0.6)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("depth h (grains)")
        ax.set_ylabel(f"local exponent of {q}")
        ax.set_title(f"{q}: dotted Sec. III, dash-dot Airy front,\n"
                     "dash-dot-dot Airy front with the continuum's source", fontsize="small")
    axes[0].legend(fontsize="x-small", frameon=False)
    ax = axes[5]
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine == "reference" and v == max(study.impulses):
            h, y = ch.series("velocity")
            ok = np.isfinite(y) & (y > 0)
            ax.loglog(h[ok], y[ok] / y[ok][0], "o", ms=2.5, mfc="none", color=colors[p],
                      label=f"p = {p:g}")
    ax.set_xlabel("depth h (grains)")
    ax.set_ylabel("leading velocity peak / its value at grain 1")
    ax.set_title(f"v_i = {max(study.impulses):g}, N = {study.grains}")
    ax.legend(fontsize="small", frameon=False)
    plots.save(axes, path)


def fig_definitions(chains: dict, study: Study, path: Path):
    axes = plots.grid(1, 2, size=(5.6, 4.0))
    ch = chains.get(("reference", 1.5, max(study.impulses), study.grains))
    if ch is not None:
        ax = axes[0]
        for name in definitions.NAMES:
            if name == "compression":
                continue
            d, a, e = local.local_exponents(*ch.definition(name))
            if len(d):
                ax.plot(d, a, lw=0.9, label=name)
        ax.axhline(theory.weak_exponents(1.5)["displacement"], color="k", ls=":", lw=0.9,
                   label="Eq. 18")
        ax.axhspan(PAPER["displacement"][0] - PAPER["displacement"][1],
                   PAPER["displacement"][0] + PAPER["displacement"][1], color="0.7", alpha=0.6,
                   label="paper ± its error")
        lo, hi = paper_range()
        ax.axvspan(lo, hi, color="C9", alpha=0.08, label="paper's range (ours)")
        ax.set_xscale("log")
        ax.set_ylim(-0.2, 0.05)
        ax.set_xlabel("depth h (grains)")
        ax.set_ylabel("local exponent of the displacement peak")
        ax.set_title("p = 3/2, v_i = 1e-3: definitions of the peak")
        ax.legend(fontsize="x-small", frameon=False)
    rows = [r for r in definition_rows(chains, study) if r["engine"] == "reference"
            and r["v_impulse"] == max(study.impulses)]
    ax = axes[1]
    names = [r["definition"] for r in rows]
    x = np.arange(len(rows))
    for dx, tag, label in ((-0.18, "paper_range", "over the paper's range"),
                           (0.18, "deep_range", "over depth/24 to the deepest grain")):
        ax.errorbar(x + dx, [r[f"{tag}_exponent"] for r in rows],
                    yerr=[(r[f"{tag}_stderr"] or 0) + (r[f"{tag}_systematic"] or 0) for r in rows],
                    fmt="o", ms=4, capsize=2, label=label)
    ax.axhspan(PAPER["displacement"][0] - PAPER["displacement"][1],
               PAPER["displacement"][0] + PAPER["displacement"][1], color="0.7", alpha=0.6)
    ax.axhline(theory.weak_exponents(1.5)["displacement"], color="k", ls=":", lw=0.9)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize="small")
    ax.set_ylabel("fitted exponent")
    ax.set_ylim(-0.2, 0.05)
    ax.set_title("exponent by definition (compression: force, off scale if so)")
    ax.legend(fontsize="x-small", frameon=False)
    plots.save(axes, path)


def fig_fit_ranges(rows: list[dict], path: Path):
    axes = plots.grid(1, 4, size=(4.2, 3.9))
    lo = np.array([r["lo"] for r in rows])
    hi = np.array([r["hi"] for r in rows])
    every = np.array([r["all_four"] for r in rows], bool)
    for ax, q in zip(axes, ("velocity", "displacement", "width", "rise_time")):
        if not rows:
            break
        b = np.array([r[q] for r in rows])
        err = np.array([r[f"{q}_stderr"] for r in rows])
        z = (b - PAPER[q][0]) / np.hypot(PAPER[q][1], np.nan_to_num(err))
        art = ax.scatter(lo, hi, c=np.clip(z, -10, 10), cmap="coolwarm", vmin=-10, vmax=10, s=9,
                         marker="s")
        m = np.array([r[f"{q}_match"] for r in rows], bool)
        ax.scatter(lo[m], hi[m], facecolors="none", edgecolors="k", s=14, lw=0.5,
                   label=f"within {MATCH_SIGMAS:g} errors ({m.sum()})")
        if every.any():
            ax.scatter(lo[every], hi[every], marker="*", color="gold", s=40,
                       label=f"all four ({every.sum()})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("fit from depth")
        ax.set_ylabel("fit to depth")
        ax.set_title(f"{q}: paper {PAPER[q][0]:+.4f} ± {PAPER[q][1]:.4f}", fontsize="small")
        ax.legend(fontsize="x-small", frameon=False, loc="lower right")
        ax.figure.colorbar(art, ax=ax, label="(fit - paper) / combined error", shrink=0.8)
    plots.save(axes, path)


def fig_front(rows: list[dict], study: Study, path: Path):
    axes = plots.grid(1, 4, size=(4.2, 3.6))
    titles = {"peak_lag": "(t_peak - tau) / s", "rise": "rise time / s",
              "peak_ratio": "second / leading velocity peak", "width": "FWHM / (c s)"}
    for ax, m in zip(axes, titles):
        for i, p in enumerate(study.ps):
            for v in study.impulses:
                sel = [r for r in rows if r["measure"] == m and r["p"] == p and r["v_impulse"] == v]
                if sel:
                    ax.semilogx([r["depth"] for r in sel], [r["measured"] for r in sel],
                                "o-" if v == max(study.impulses) else "s--", color=f"C{i}", ms=3,
                                lw=0.8, mfc="none", label=f"p = {p:g}, v_i = {v:g}")
        sel = [r for r in rows if r["measure"] == m]
        if sel:
            ax.axhline(sel[0]["airy"], color="k", ls=":", lw=1, label="Airy front")
        ax.set_xlabel("depth h (grains)")
        ax.set_title(titles[m])
    axes[0].legend(fontsize="x-small", frameon=False)
    plots.save(axes, path)


def _atomic_figure(fn, path: Path, *args):
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fn(*args, tmp)
    os.replace(tmp, path)


# -- the README ---------------------------------------------------------------------

def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"


def _num(x, digits=4, sign=True):
    if x is None or not np.isfinite(x):
        return "n/a"
    return f"{x:+.{digits}f}" if sign else f"{x:.{digits}f}"


def readme(study: Study, chains: dict, facts: dict) -> str:
    lo_p, hi_p = paper_range()
    shape = theory.airy_shape()
    strong, weak = max(study.impulses), min(study.impulses)
    lines = [f"# Beyond the paper's depth (`{facts['command']}`: chains of {study.grains} grains)", "",
             f"Generated by `{facts['command']}`; every number below is computed from the files "
             "beside this one. The reasoning "
             "(the Airy front, its predictions) is in docs/asymptotics.md.",
             f"{facts['scenes']} scenes ({facts['computed']} computed in this run, {facts['cached']} "
             f"reused, {facts['failed']} failed); this run took {_duration(facts['wall_s'])}. "
             f"Estimated for this study on {facts['estimate']['cores']} cores: "
             f"{_duration(facts['estimate']['wall_s_fast'])} with the compiled reference "
             f"({RATE_FAST:.1e} atom-steps/s), {_duration(facts['estimate']['wall_s_numpy'])} with "
             f"NumPy's ({RATE_NUMPY:.1e}); LAMMPS at {RATE_LAMMPS:.1e} (`asymptotics.estimate`: "
             "atom-steps of each scene's plan, its window included, over these throughputs; no "
             "per-step overhead).",
             f"Long chains: the reference integrator (windowed), p = "
             f"{', '.join(f'{p:g}' for p in study.ps)}, v_i = {', '.join(f'{v:g}' for v in study.impulses)}; "
             f"probes and snapshots {study.per_decade} per decade of depth. Local exponent: the "
             f"log-log slope over a factor {local.WINDOW:g} either side of each depth, ± its "
             "standard error (analysis/local.py).", ""]

    lines += ["## Local exponents against depth", "",
              "`local_exponents.csv`, `local_exponents.png`. Beside them: Sec. III's exponent "
              "(the saddle-point theory, Eqs. 11-25) and the Airy front's local exponent at the "
              "same depth, for a flat source (its deep limit is Sec. III's) and for the "
              "continuum's source V ~ omega^sigma (docs/asymptotics.md).", "",
              "| p | v_i | quantity | depth | local exponent | Sec. III | Airy front | Airy, continuum source | data - Sec. III | data - front | data - front (source) |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    table = local_table(chains, study)
    lines.insert(-2, f"v_i = {strong:g} here; `local_exponents.csv` has v_i = {weak:g} too, and "
                     "the next section compares the two.")
    lines.insert(-2, "")
    for r in (r for r in table if r["v_impulse"] == strong):
        tag = " (deepest)" if r.get("deepest") else ""
        lines.append(f"| {r['p']:g} | {r['v_impulse']:g} | {r['quantity']} | {r['depth']:.0f}{tag} | "
                     f"{_num(r['local_exponent'])} ± {_num(r['stderr'], sign=False)} | "
                     f"{_num(r['saddle_theory'])} | {_num(r['front_theory'])} | "
                     f"{_num(r['front_source_theory'])} | "
                     f"{_num(r['local_exponent'] - r['saddle_theory'])} | "
                     f"{_num(r['local_exponent'] - r['front_theory'])} | "
                     f"{_num(r['local_exponent'] - r['front_source_theory'])} |")
    lines += [""] + facts["local_statements"]

    lim = facts["limit_rows"]
    if lim:
        lines += ["", "## Deep limits", "",
                  "Each local exponent extrapolated to infinite depth: alpha(h) = alpha_inf + "
                  f"B h^-lam fitted to the estimates within {local.EXTRAPOLATE_DECADES:g} decades "
                  "of the deepest (`limits.csv`; error: the fit's standard error plus the change "
                  "when that span is a third of a decade shorter or longer). Sec. III's "
                  "exponents are the Airy front's limits for a flat source; the continuum's "
                  "source V ~ omega^sigma, sigma = 1/2 - 1/(p+1), moves velocity and "
                  "displacement by -sigma (1 - 3 beta/2)/3.", "",
                  "| p | quantity | deepest local (h) | limit | lam | Sec. III | Airy, continuum source |",
                  "|---|---|---|---|---|---|---|"]
        for r in lim:
            if r["v_impulse"] != strong:
                continue
            err = (r["stderr"] or 0.0) + (r["systematic"] if np.isfinite(r["systematic"]) else 0.0)
            lines.append(f"| {r['p']:g} | {r['quantity']} | {r['deepest']:+.4f} "
                         f"({r['deepest_depth']:.0f}) | "
                         + (f"{r['limit']:+.4f} ± {err:.4f} | {r['lam']:.2f}"
                            if np.isfinite(r["limit"]) else "no decay found | n/a")
                         + f" | {r['saddle_theory']:+.4f} | {r['front_source']:+.4f} |")
        lines += [""] + facts["limit_statements"]

    nl = nonlinear_rows(chains, study)
    if nl:
        lines += ["", f"## What belongs to the nonlinearity: v_i = {strong:g} against {weak:g}", "",
                  "Largest difference of the local exponents of the two impulses (same chain, same "
                  "probes), from a depth on:", "",
                  "| p | quantity | from depth | max difference | at depth |", "|---|---|---|---|---|"]
        for r in nl:
            lines.append(f"| {r['p']:g} | {r['quantity']} | {r['from_depth']:.0f} | "
                         f"{r['max_abs_difference']:.4f} | {r['at_depth']:.0f} |")

    fr = facts["front_rows"]
    if fr:
        lines += ["", "## The leading front: Airy's parameter-free numbers", "",
                  "s(h) = (D/8)^(1/3), D = sum of 1/c^3 and tau = sum of 1/c over the contacts "
                  "above (c the static chain's sound speed, grains per unit time). The Airy "
                  f"front puts the leading peak {-shape['first_max']:.4f} s behind tau, its rise "
                  f"(half height to peak) at {shape['rise']:.4f} s, the second-leading velocity "
                  f"peak at {shape['peak_ratio']:.4f} of the leading one and the leading lobe's "
                  f"FWHM at {shape['fwhm']:.4f} c s (`front.csv`, `front.png`).", "",
                  "| p | v_i | measure | depth | measured | Airy | measured / Airy |",
                  "|---|---|---|---|---|---|---|"]
        shown = [r for r in fr if r["v_impulse"] == strong]
        deepest = {}
        for r in shown:
            k = (r["p"], r["measure"])
            deepest[k] = max(deepest.get(k, 0.0), r["depth"])
        for r in shown:
            if not (r["depth"] == deepest[(r["p"], r["measure"])]
                    or any(abs(math.log(r["depth"] / x)) < math.log(1.3) for x in (10, 100, 1e3, 1e4))):
                continue
            lines.append(f"| {r['p']:g} | {r['v_impulse']:g} | {r['measure']} | {r['depth']:.0f} | "
                         f"{r['measured']:.4f} | {r['airy']:.4f} | {r['ratio']:.4f} |")
        lines += [""] + facts["front_statements"]

    lines += ["", "## The displacement peak: definitions", "",
              f"`definitions.csv`, `displacement_definitions.png`. The paper's range as this "
              f"project fits it at 3000 grains: {lo_p:.0f}-{hi_p:.0f}; the paper's number "
              f"{PAPER['displacement'][0]:+.4f} ± {PAPER['displacement'][1]:.4f}, Eq. 18 "
              f"{theory.weak_exponents(1.5)['displacement']:+.4f}. Errors: ± stderr (sys: range "
              "moved by x1.5); drift: the local exponent's spread over the range.", "",
              "| engine | grains | v_i | definition | paper's range | drift | depth/24 to deepest | range | drift |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in facts["definition_rows"]:
        lines.append(f"| {r['engine']} | {r['grains']} | {r['v_impulse']:g} | {r['definition']} | "
                     f"{_num(r['paper_range_exponent'])} ± {_num(r['paper_range_stderr'], sign=False)} "
                     f"(sys {_num(r['paper_range_systematic'], sign=False)}) | "
                     f"{_num(r['paper_range_drift'], sign=False)} | "
                     f"{_num(r['deep_range_exponent'])} ± {_num(r['deep_range_stderr'], sign=False)} | "
                     f"{r['deep_range']} | {_num(r['deep_range_drift'], sign=False)} |")
    lines += [""] + facts["definition_statements"]

    fit = facts["fit_ranges"]
    lines += ["", "## The fit range: what reproduces the paper's four numbers", ""]
    if fit["ranges"]:
        lines += [f"`fit_ranges.csv`, `fit_ranges.png`: p = 3/2, v_i = {strong:g}, {fit['ranges']} "
                  f"fit ranges over the probes from grain 5 to {fit['deepest']:.0f}, each spanning "
                  f"at least a factor {MIN_SPAN:g}. A fit reproduces a paper number when it is "
                  f"within {MATCH_SIGMAS:g} combined errors (the paper's and the fit's standard "
                  "error).", "",
                  "| quantity | paper | ranges that reproduce it | closest fit | its range |",
                  "|---|---|---|---|---|"]
        for q, info in fit["by_quantity"].items():
            lines.append(f"| {q} | {PAPER[q][0]:+.4f} ± {PAPER[q][1]:.4f} | {info['count']} | "
                         f"{_num(info['closest'])} | {info['closest_range']} |")
        lines += ["", *fit["statements"]]
        offsets = facts["offsets"]
        if offsets:
            lines += ["", "Depth counted from another origin (h + h0), over the paper's range:", "",
                      "| h0 | velocity | displacement | width | rise_time |", "|---|---|---|---|---|"]
            for r in offsets:
                lines.append(f"| {r['offset']:+g} | {_num(r['velocity'])} | {_num(r['displacement'])} | "
                             f"{_num(r['width'])} | {_num(r['rise_time'])} |")
    else:
        lines.append("No p = 3/2 long chain is stored: no fit-range study.")

    if facts["paper_statements"]:
        lines += ["", "## What it means for the paper's exponents", "",
                  f"p = 3/2, v_i = {strong:g}, this study's long chain:", ""] + facts["paper_statements"]

    lr = facts["lammps_rows"]
    lines += ["", "## LAMMPS alongside", ""]
    if lr:
        lines += ["Each LAMMPS scene runs beside the reference on the same probes (docs/crosscheck.md: "
                  "max dv/v is max|v_LAMMPS - v_ref| / max|v_ref| at the worst probe; the verdict "
                  "allows the tolerance plus LAMMPS's rounding floor; resolution is that floor "
                  "over the smallest reached probe's peak). Exponents over the paper's range (cut "
                  "at the chain's deepest grain), LAMMPS's own and the long reference chain's.", "",
                  "| p | grains | cross-check | max dv/v | tolerance | resolution | velocity, LAMMPS | reference | displacement, LAMMPS | reference |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in lr:
            diff = r["max_rel_velocity_diff"]
            tol, res = r["tolerance"], r["resolution"]
            lines.append(f"| {r['p']:g} | {r['grains']} | {r['status']} | "
                         f"{'n/a' if diff is None else format(diff, '.2e')} | "
                         f"{'n/a' if tol is None else format(tol, '.2e')} | "
                         f"{'n/a' if res is None else format(res, '.2e')} | "
                         f"{_num(r['velocity_lammps'])} | {_num(r['velocity_reference'])} | "
                         f"{_num(r['displacement_lammps'])} | {_num(r['displacement_reference'])} |")
    else:
        lines.append("No LAMMPS scene is stored.")
    for scene, why in study.lammps_refused():
        lines.append(f"- Not run in LAMMPS: p = {scene.p:g}, {scene.grains} grains, v_i = "
                     f"{scene.v_impulse:g}: {why}.")
    if facts.get("precision"):
        lines += ["", "LAMMPS's precision against chain length: `lammps_precision.csv`, "
                  "`lammps_precision.png`."]
    if facts["failures"]:
        lines += ["", "## Failed scenes", ""] + [
            f"- {e['key']}: p = {e['inputs']['p']:g}, v_i = {e['inputs']['v_impulse']:g}, "
            f"{e['inputs']['grains']} grains, {e['inputs']['engine']}: {e.get('message')}"
            for e in facts["failures"]]
    lines += ["", "## Files", "",
              "- `local_exponents.csv`: p, v_impulse, quantity, depth (grains), local_exponent, stderr.",
              "- `local_exponents.png`: local exponents against depth, with Sec. III and the Airy front.",
              "- `front.csv` / `front.png`: the Airy front's numbers against the data.",
              "- `limits.csv`: each local exponent extrapolated to infinite depth.",
              "- `definitions.csv` / `displacement_definitions.png`: the displacement peak by definition.",
              "- `fit_ranges.csv` / `fit_ranges.png`: every fit range against the paper's numbers.",
              "- `lammps.csv`: LAMMPS's scenes, cross-checks and exponents.",
              "- `summary.json`: the statements' numbers, the time estimate, the scene index.",
              "- `index.json`, `scenes/`: the stored scenes (not committed; rebuilt on demand)."]
    return "\n".join(lines) + "\n"


# -- statements, each computed ---------------------------------------------------------

def local_statements(table: list[dict], study: Study) -> list[str]:
    out = []
    strong = max(study.impulses)
    for p in study.ps:
        for q in QUANTITIES:
            sel = [r for r in table if r["p"] == p and r["v_impulse"] == strong
                   and r["quantity"] == q and not r.get("deepest")]
            deep = [r for r in table if r["p"] == p and r["v_impulse"] == strong
                    and r["quantity"] == q and r.get("deepest")]
            if len(sel) < 2 or not deep:
                continue
            d = deep[0]
            gaps = {t: abs(d["local_exponent"] - d[t]) if np.isfinite(d[t]) else math.inf
                    for t in THEORIES}
            best = min(gaps.values())
            closer = " and ".join(THEORIES[t] for t in THEORIES if gaps[t] - best <= 1e-9)
            if "and" in closer:
                closer += " (equal here)"
            spread = max(r["local_exponent"] for r in sel) - min(r["local_exponent"] for r in sel)
            within = abs(d["local_exponent"] - d["saddle_theory"]) <= 2 * d["stderr"]
            out.append(f"- p = {p:g}, {q}: from {sel[0]['local_exponent']:+.4f} at h = "
                       f"{sel[0]['depth']:.0f} to {d['local_exponent']:+.4f} ± {d['stderr']:.4f} at "
                       f"h = {d['depth']:.0f} (spread {spread:.4f} over the table's depths); "
                       f"deepest, {d['local_exponent'] - d['saddle_theory']:+.4f} from Sec. III "
                       f"({'within' if within else 'beyond'} 2 stderr), "
                       f"{d['local_exponent'] - d['front_theory']:+.4f} from the Airy front, "
                       f"{d['local_exponent'] - d['front_source_theory']:+.4f} from it with the "
                       f"continuum's source; closest to {closer}.")
    return out


def front_statements(rows: list[dict], study: Study) -> list[str]:
    out = []
    for m in ("peak_lag", "rise", "peak_ratio", "width"):
        sel = [r for r in rows if r["measure"] == m and r["v_impulse"] == max(study.impulses)]
        if not sel:
            continue
        deepest = {}
        for r in sel:
            if r["p"] not in deepest or r["depth"] > deepest[r["p"]]["depth"]:
                deepest[r["p"]] = r
        text = "; ".join(f"p = {p:g}: {r['ratio']:.3f} at h = {r['depth']:.0f}"
                         for p, r in sorted(deepest.items()))
        worst = max(abs(r["ratio"] - 1.0) for r in deepest.values())
        out.append(f"- {m}, measured / Airy at the deepest depth: {text} "
                   f"({'within' if worst <= 0.05 else 'beyond'} 5 % for every p).")
    return out


def definition_statements(rows: list[dict]) -> list[str]:
    out = []
    target, sigma = PAPER["displacement"]
    eq18 = theory.weak_exponents(1.5)["displacement"]
    for r in rows:
        if r["engine"] != "reference" or r["definition"] == "compression":
            continue
        b, e = r["paper_range_exponent"], r["paper_range_stderr"]
        if not np.isfinite(b):
            continue
        ok = abs(b - target) <= MATCH_SIGMAS * math.hypot(sigma, e)
        out.append(f"- v_i = {r['v_impulse']:g}, {r['definition']}: {b:+.4f} over the paper's range, "
                   f"{b - target:+.4f} from the paper ({'reproduces' if ok else 'does not reproduce'} "
                   f"it within {MATCH_SIGMAS:g} errors), {b - eq18:+.4f} from Eq. 18; deeper "
                   f"({r['deep_range']}) {_num(r['deep_range_exponent'])}.")
    return out


CROSSINGS_FROM = 10.0   # past the impulse's own transient (the fits' shallowest start)


def crossings(depth, alpha, value: float) -> list[float]:
    """Depths where the local exponent passes ``value`` (interpolated in ln h)."""
    out = []
    for k in range(len(alpha) - 1):
        a0, a1 = alpha[k] - value, alpha[k + 1] - value
        if a0 == 0.0:
            out.append(float(depth[k]))
        elif a0 * a1 < 0.0:
            x0, x1 = math.log(depth[k]), math.log(depth[k + 1])
            out.append(float(math.exp(x0 + a0 / (a0 - a1) * (x1 - x0))))
    return out


def paper_statements(ch: Chain | None) -> list[str]:
    """Where on the p = 3/2, v_i = 1e-3 chain each of the paper's numbers is the local
    exponent, and what the local exponent does over results/paper's fit range."""
    if ch is None:
        return []
    lo, hi = paper_range()
    out = []
    for q in ("velocity", "displacement", "width", "rise_time"):
        d, a, e = local.local_exponents(*ch.series(q))
        if len(a) < 2:
            continue
        past = d >= CROSSINGS_FROM
        at = crossings(d[past], a[past], PAPER[q][0])
        m = (d >= lo) & (d <= hi)
        where = (", ".join(f"{x:.0f}" for x in at) if at else
                 f"nowhere from {CROSSINGS_FROM:g} to {d[-1]:.0f}")
        text = (f"- {q}: the paper's {PAPER[q][0]:+.4f} is the local exponent at h = {where}")
        if m.any():
            text += (f"; over results/paper's range {lo:.0f}-{hi:.0f} the local exponent goes from "
                     f"{a[m][0]:+.4f} to {a[m][-1]:+.4f}")
        text += f"; deepest, {a[-1]:+.4f} ± {e[-1]:.4f} at h = {d[-1]:.0f}."
        out.append(text)
    return out


def fit_range_summary(rows: list[dict], deepest: float) -> dict:
    info = {"ranges": len(rows), "deepest": deepest, "by_quantity": {}, "statements": []}
    if not rows:
        return info
    for q in ("velocity", "displacement", "width", "rise_time"):
        m = [r for r in rows if r[f"{q}_match"]]
        close = min(rows, key=lambda r: abs(r[q] - PAPER[q][0]) if np.isfinite(r[q]) else math.inf)
        info["by_quantity"][q] = {"count": len(m), "closest": close[q],
                                  "closest_range": f"{close['lo']:.0f}-{close['hi']:.0f}"}
    every = [r for r in rows if r["all_four"]]
    anydef = [r for r in rows if r["all_four_any_definition"]]
    info["all_four"] = len(every)
    info["all_four_any_definition"] = len(anydef)

    def score(r):
        return sum(((r[q] - PAPER[q][0]) / math.hypot(PAPER[q][1], r[f"{q}_stderr"] or 0.0)) ** 2
                   for q in ("velocity", "displacement", "width", "rise_time"))
    finite = [r for r in rows if all(np.isfinite(r[q]) for q in PAPER)]
    best = min(finite, key=score) if finite else None
    st = info["statements"]
    if every:
        lo = min(r["lo"] for r in every), max(r["lo"] for r in every)
        hi = min(r["hi"] for r in every), max(r["hi"] for r in every)
        st.append(f"- {len(every)} of {len(rows)} ranges reproduce all four numbers with this "
                  f"project's definitions (from grain {lo[0]:.0f}-{lo[1]:.0f}, to grain "
                  f"{hi[0]:.0f}-{hi[1]:.0f}).")
    else:
        st.append(f"- None of the {len(rows)} ranges reproduces all four numbers with this "
                  "project's definitions.")
    if anydef and not every:
        names = sorted({n for r in anydef for n in definitions.NAMES
                        if r[f"displacement_{n}_match"]})
        st.append(f"- {len(anydef)} reproduce all four when the displacement peak may take any "
                  f"of the definitions (those that do: {', '.join(names)}).")
    elif not anydef:
        st.append("- None does with any of the displacement definitions either.")
    if best is not None:
        st.append(f"- Closest range overall (least summed squared deviation in combined errors): "
                  f"{best['lo']:.0f}-{best['hi']:.0f}: velocity {best['velocity']:+.4f}, "
                  f"displacement {best['displacement']:+.4f}, width {best['width']:+.4f}, "
                  f"rise time {best['rise_time']:+.4f} (chi^2 {score(best):.1f} over 4).")
        info["best"] = {k: best[k] for k in ("lo", "hi", "velocity", "displacement", "width",
                                             "rise_time")}
    for q in ("velocity", "displacement", "width", "rise_time"):
        if info["by_quantity"][q]["count"] == 0:
            st.append(f"- No range reproduces the paper's {q} ({PAPER[q][0]:+.4f}); the closest "
                      f"is {info['by_quantity'][q]['closest']:+.4f} "
                      f"({info['by_quantity'][q]['closest_range']}).")
    return info


# -- the job ------------------------------------------------------------------------

def lammps_precision(out: Path, quick: bool, progress) -> list[dict]:
    """LAMMPS's precision against chain length and impulse, against its
    prediction (``lammps_precision.csv`` and ``.png`` in ``out``; see
    ``jobs.precision``)."""
    from . import precision
    progress("LAMMPS's precision over chain length and impulse")
    return precision.measure(out, quick=quick, progress=progress)


def command_line(quick: bool, grains: int | None) -> str:
    return ("granchain asymptotics" + (" --quick" if quick else "")
            + (f" --grains {grains}" if grains is not None else ""))


def run(out, quick: bool = False, grains: int | None = None, jobs: int | None = None,
        quiet: bool = False, scheduler: str | None = None, cluster: dict | None = None,
        stream=sys.stderr) -> dict:
    """Run the study's scenes (reusing stored ones) and write every table, figure
    and the README into ``out``; returns the summary."""
    t0 = time.perf_counter()
    study = study_for(quick, grains)
    out = store.check_writable(out, index=INDEX)
    out.mkdir(parents=True, exist_ok=True)

    def note(msg):
        if not quiet:
            stream.write(f"granchain: {msg}\n")
            stream.flush()

    est = estimate(study)
    note(f"{len(study.scenes())} scenes; estimated {_duration(est['wall_s_fast'])} on 2 cores "
         f"with the compiled reference, {_duration(est['wall_s_numpy'])} with NumPy's")
    entries = run_scenes(study, out, jobs=jobs, scheduler=scheduler, cluster=cluster, quiet=quiet,
                         stream=stream)
    note("analysis: local exponents, the front, definitions, fit ranges")
    chains = load(study, out)
    rows = local_rows(chains)
    store.write_csv(out / "local_exponents.csv", rows,
                    ["p", "v_impulse", "quantity", "depth", "local_exponent", "stderr"])
    table = local_table(chains, study)
    fr = front_rows(chains)
    store.write_csv(out / "front.csv", fr, ["p", "v_impulse", "measure", "depth", "measured", "airy",
                                            "ratio"])
    defs = definition_rows(chains, study)
    store.write_csv(out / "definitions.csv", defs, DEFINITION_COLUMNS)
    weak15 = chains.get(("reference", 1.5, max(study.impulses), study.grains))
    ranges = fit_range_rows(weak15) if weak15 is not None else []
    store.write_csv(out / "fit_ranges.csv", ranges, FIT_RANGE_COLUMNS)
    deepest = float(np.nanmax(weak15.peaks["depth"])) if weak15 is not None else math.nan
    fit_info = fit_range_summary(ranges, deepest)
    limits = limit_rows(chains)
    store.write_csv(out / "limits.csv", limits, LIMIT_COLUMNS)
    lr = lammps_rows(chains, study)
    store.write_csv(out / "lammps.csv", lr, ["p", "v_impulse", "grains", "status",
                                             "max_rel_velocity_diff", "tolerance",
                                             "resolution", "fit_lo",
                                             "fit_hi", "velocity_lammps", "velocity_reference",
                                             "displacement_lammps", "displacement_reference"])
    _atomic_figure(lambda path: fig_local(chains, study, path), out / "local_exponents.png")
    _atomic_figure(lambda path: fig_definitions(chains, study, path),
                   out / "displacement_definitions.png")
    _atomic_figure(lambda path: fig_fit_ranges(ranges, path), out / "fit_ranges.png")
    _atomic_figure(lambda path: fig_front(fr, study, path), out / "front.png")
    precision = lammps_precision(out, quick, note)
    failures = [e for e in entries if e["status"] in ("failed", "pending")]
    facts = {"scenes": len(entries), "command": command_line(quick, grains),
             "computed": sum(e.get("source") == "computed" for e in entries),
             "cached": sum(e.get("source") == "cached" for e in entries),
             "failed": len(failures), "failures": failures, "estimate": est,
             "local_statements": local_statements(table, study),
             "front_rows": fr, "front_statements": front_statements(fr, study),
             "definition_rows": defs, "definition_statements": definition_statements(defs),
             "fit_ranges": fit_info, "offsets": offset_rows(weak15) if weak15 is not None else [],
             "lammps_rows": lr, "precision": precision, "paper_statements": paper_statements(weak15),
             "limit_rows": limits, "limit_statements": limit_statements(limits, study)}
    facts["wall_s"] = time.perf_counter() - t0
    summary = {"study": dataclasses.asdict(study), "paper_range": list(paper_range()),
               "wall_s": facts["wall_s"], "estimate": est, "fit_ranges": fit_info,
               "local": table, "nonlinear": nonlinear_rows(chains, study), "limits": limits,
               "scenes": entries, "airy": theory.airy_shape()}
    store.write_json(out / "summary.json", summary)
    store.write_atomic(out / "README.md", readme(study, chains, facts))
    return {"out": str(out), "failures": failures, "scenes": len(entries),
            "computed": facts["computed"], "cached": facts["cached"], "wall_s": facts["wall_s"],
            "fit_ranges": fit_info}
