"""Work-precision benchmark: run time against error, for every knob of a run.

Each benchmark scene is first solved to convergence: the reference integrator
with the fourth-order symplectic scheme, the step halved until the measured
peaks stop changing (``CONVERGED``), sampled finely. Every configuration (the
LAMMPS table's style, length and spacing, pair lepton, the step, the dump
interval, the literal geometry, and the in-house schemes) then runs ``repeats``
times after a warm-up; its best wall time is set against its error on what
users read: the leading velocity peak and arrival time at every probe the
signal reaches, and the fitted exponents.

Beside the grid: the tailored deck against a naive deck of the default scene
and what each saving is worth alone; atom-steps per second of LAMMPS and the
reference on one scene and step; batched and windowed reference runs; LAMMPS
under ``mpiexec -n 2`` against the serial run.
"""

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import plots, store
from ..analysis import fits, observables
from ..engines import deck, reference, registry
from ..model import window as windows
from ..model.plan import Plan, plan as make_plan
from ..model.scene import Scene

SCENES = {
    "weak": dict(grains=1000),
    "strong": dict(grains=1000, v_impulse=1e3),
    "p1.2": dict(grains=1000, p=1.2),
    "p2.0": dict(grains=1000, p=2.0),
    "default": dict(),
}
SMOKE_SCENES = {"weak": dict(grains=150), "strong": dict(grains=150, v_impulse=1e3)}
SMOKE_CONVERGED = 1e-6
CONVERGED = 1e-8           # converged: the peaks move less than this under a halved step
CONVERGED_SAMPLES = 256    # samples per period in the converged solution (sampling error ~5e-9)
EXPONENTS = ("velocity", "displacement", "speed", "rise_time")
NAIVE_GRAINS = 5000        # the naive deck's fixed chain
NAIVE_STEP = 1e-4          # and its fixed step
NAIVE_THERMO = 10
NAIVE_DUMP_SAMPLES = 10    # the naive deck dumps every grain every 10th probe sample
MPI_GRAINS = (1000, 3000, 10000, 30000)
MPI_STEPS = 20000


@dataclasses.dataclass(frozen=True)
class Config:
    """One point of the grid: an engine (by its name in ``registry.ENGINES``) and
    what differs from the scene's own choice."""

    label: str
    engine: str = "lammps"
    changes: tuple = ()                    # Scene.replace(**dict(changes))
    style: deck.Style = deck.TAILORED

    def plan(self, base: Scene) -> Plan:
        return make_plan(base.replace(**dict(self.changes)))

    @property
    def family(self) -> str:
        """``lammps`` or ``reference`` (the in-house integrator)."""
        return "lammps" if self.engine == "lammps" else "reference"

    def settings(self, plan: Plan) -> dict:
        s = plan.scene
        out = {"timestep": plan.dt, "sample_every": plan.budget.sample_every}
        if self.engine == "lammps":
            out.update(pair=s.pair, table_style=s.table_style, table_spacing=s.table_spacing,
                       table_length=deck.layout(plan).table_length, compact_deck=s.compact_deck)
        else:
            out.update(scheme=self.engine)
        return out


def configs(scene: Scene, smoke: bool = False) -> list[Config]:
    """The grid for one scene: each knob varied alone from the scene's choice."""
    pl = make_plan(scene)
    dt, n = pl.dt, deck.layout(pl).table_length
    tab = lambda style, spacing, k: Config(   # noqa: E731
        f"table {style} {spacing} x{k:g}", changes=(("table_style", style), ("table_spacing", spacing),
                                                   ("table_points", max(100, round(n * k)))))
    out = [Config("tailored")]
    if smoke:
        return out + [tab("linear", "rsq", 1), Config("step x2", changes=(("timestep", 2 * dt),)),
                      Config("reference verlet", "verlet"),
                      Config("reference yoshida4 x4", "yoshida4", (("timestep", 4 * dt),)),
                      Config("reference gear3 x2", "gear3", (("timestep", 2 * dt),))]
    out += [tab("spline", "rsq", k) for k in (1 / 16, 1 / 4, 4)]
    out += [tab("linear", "rsq", k) for k in (1, 4, 16)]
    out += [tab("spline", "r", k) for k in (1, 4)]
    out += [Config("lepton", changes=(("pair", "lepton"),))]
    out += [Config(f"step x{k:g}", changes=(("timestep", k * dt),)) for k in (2, 0.5, 0.25)
            if k * dt < pl.bounds.stability_limit]
    out += [Config(f"samples {k:g}/period", changes=(("samples_per_period", k),)) for k in (16, 24, 64)]
    out += [Config("literal geometry", changes=(("compact_deck", False),))]
    out += [Config(f"reference verlet x{k:g}", "verlet", (("timestep", k * dt),)) for k in (1, 0.5)]
    out += [Config(f"reference yoshida4 x{k:g}", "yoshida4", (("timestep", k * dt),))
            for k in (1, 2, 4)]
    out += [Config(f"reference gear3 x{k:g}", "gear3", (("timestep", k * dt),)) for k in (1, 2)]
    return out


# -- measuring one run ----------------------------------------------------

def _peaks(traj, plan: Plan):
    return observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement,
                                      plan.scene.v_impulse)


def _lammps_once(plan: Plan, style: deck.Style, folder: Path, ranks: int = 0):
    """Run the deck in ``folder``; (LAMMPS wall time, trajectory). ranks 0: in-process."""
    res = registry.Lammps(ranks).run(plan, folder, style)
    return res.wall_s, res.trajectory


def run_config(base: Scene, config: Config, work: Path, repeats: int):
    """(plan, best wall time, atom-steps, peaks) of one configuration."""
    plan = config.plan(base)
    engine = registry.get(config.engine)
    runs = [engine.run(plan, work / "run", config.style) for _ in range(repeats)]
    res = runs[-1]
    return plan, min(r.wall_s for r in runs), res.atom_steps, _peaks(res.trajectory, plan)


# -- the converged solution ------------------------------------------------

@dataclasses.dataclass
class Converged:
    peaks: observables.Peaks
    exponents: dict
    timestep: float
    change: float               # largest relative change of the peaks at the last halving
    wall_s: float


def _exponents(peaks, plan: Plan) -> dict:
    fitted = fits.fit_peaks(peaks, plan)
    return {q: (None if fitted[q] is None else fitted[q]["exponent"]) for q in EXPONENTS}


def _peak_change(a, b) -> float:
    ok = np.isfinite(a.v_peak) & np.isfinite(b.v_peak) & (a.grain > 1)
    dv = np.abs(a.v_peak[ok] / b.v_peak[ok] - 1.0)
    dt = np.abs(a.t_arrival[ok] / b.t_arrival[ok] - 1.0)
    return float(max(dv.max(initial=0.0), dt.max(initial=0.0)))


def converge(scene: Scene, progress=lambda m: None, max_halvings: int = 6,
             threshold: float = CONVERGED) -> Converged:
    """Halve the fourth-order step from the scene's own until the peaks stop changing."""
    t0 = time.perf_counter()
    base = make_plan(scene)
    dt = base.dt
    last = None
    for _ in range(max_halvings):
        pl = make_plan(scene.replace(timestep=dt, samples_per_period=CONVERGED_SAMPLES))
        pk = _peaks(registry.get("yoshida4").run(pl).trajectory, pl)
        if last is not None:
            change = _peak_change(pk, last)
            progress(f"  converging: step {dt:.3g}, peaks change {change:.1e}")
            if change < threshold:
                return Converged(pk, _exponents(pk, base), dt, change, time.perf_counter() - t0)
        last = pk
        dt /= 2.0
    return Converged(last, _exponents(last, base), 2 * dt, change, time.perf_counter() - t0)


def errors(peaks, plan: Plan, conv: Converged) -> dict:
    """Largest relative error of the leading peak and arrival over the probes the
    signal reaches (grain 1 excepted: its peak is the impulse), and of the
    exponents (absolute)."""
    ok = np.isfinite(conv.peaks.v_peak) & (conv.peaks.grain > 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ev = np.abs(peaks.v_peak[ok] / conv.peaks.v_peak[ok] - 1.0)
        et = np.abs(peaks.t_arrival[ok] / conv.peaks.t_arrival[ok] - 1.0)
    missing = int(np.sum(~np.isfinite(ev)))
    ours = _exponents(peaks, plan)
    de = [abs(ours[q] - conv.exponents[q]) for q in EXPONENTS
          if ours[q] is not None and conv.exponents[q] is not None]
    return {"v_peak": float(np.nanmax(ev)) if missing == 0 else math.inf,
            "t_arrival": float(np.nanmax(et)) if missing == 0 else math.inf,
            "exponent": float(max(de)) if de else math.inf,
            "worst_grain": int(conv.peaks.grain[ok][np.nanargmax(ev)]) if missing == 0 else None}


# -- the parts beside the grid ---------------------------------------------

def naive_scene(scene: Scene, grains: int = NAIVE_GRAINS) -> Scene:
    """The same measurement without planning: a fixed long chain, a fixed small
    step, a run until the wave reaches the floor."""
    base = make_plan(scene)
    long = scene.replace(grains=max(grains, base.grains), depth=base.schedule.measured_depth)
    lp = make_plan(long)
    return long.replace(timestep=min(NAIVE_STEP, base.dt),
                        duration=lp.travel.travel_time(lp.grains))


def _naive_style(plan: Plan, *only: str) -> deck.Style:
    """The naive deck's extras (all of them, or only those named): energy every
    NAIVE_THERMO steps, every grain dumped at the probes' cadence, a rebuild
    check every step, the generous table."""
    fields = dict(neighbor_check=True, thermo_every=NAIVE_THERMO,
                  full_dump_every=NAIVE_DUMP_SAMPLES * plan.budget.sample_every,
                  generous_table=True)
    return deck.Style(**{k: v for k, v in fields.items() if not only or k in only})


def savings(scene: Scene, conv: Converged, work: Path, repeats: int, progress,
            naive_grains: int = NAIVE_GRAINS) -> dict:
    """The tailored deck against the naive one (timed once: it is long), and each
    saving on its own."""
    tailored = make_plan(scene)
    naive = make_plan(naive_scene(scene, naive_grains))
    sc = tailored.schedule
    cases = {
        "tailored": (tailored, deck.TAILORED),
        "naive": (naive, _naive_style(naive)),
        "chain length": (make_plan(scene.replace(grains=naive.grains, depth=sc.measured_depth,
                                                 duration=sc.run_time)), deck.TAILORED),
        "run length": (make_plan(scene.replace(duration=max(
            sc.run_time, tailored.travel.travel_time(tailored.grains)))), deck.TAILORED),
        "time step": (make_plan(scene.replace(timestep=naive.dt)), deck.TAILORED),
        "dumps": (tailored, _naive_style(tailored, "full_dump_every")),
        "thermo": (tailored, _naive_style(tailored, "thermo_every")),
        "neighbour list": (tailored, _naive_style(tailored, "neighbor_check")),
        "table": (tailored, _naive_style(tailored, "generous_table")),
    }
    out = {}
    for name, (pl, style) in cases.items():
        walls = []
        for _ in range(1 if name == "naive" else repeats):
            wall, traj = _lammps_once(pl, style, work / "run")
            walls.append(wall)
        err = errors(_peaks(traj, pl), pl, conv)
        out[name] = {"wall_s": min(walls), "grains": pl.grains, "steps": pl.steps,
                     "timestep": pl.dt, "style": dataclasses.asdict(style), "errors": err}
        progress(f"  {name:<15} {min(walls):8.2f} s   v_peak error {err['v_peak']:.2e}")
    base = out["tailored"]["wall_s"]
    for name, entry in out.items():
        entry["factor"] = entry["wall_s"] / base
    return out


def kernel_limit(plan: Plan) -> dict:
    """The compiled Verlet kernel alone over the plan's whole run, in one call:
    no sampling, no window, no Python between steps. The ceiling of this
    arithmetic on this machine, beside which the engines' throughputs stand."""
    from ..engines import kernels
    state = reference.start([plan], "verlet", plan.dt, "compiled")
    t0 = time.perf_counter()
    state.advance(plan.steps)
    wall = time.perf_counter() - t0
    return {"wall_s": wall, "atom_steps_per_s": plan.grains * plan.steps / wall,
            "first_call_s": kernels.first_call_s}


LAMMPS_PAIRS = 3     # plain/window pairs of LAMMPS runs in ``throughput``


def throughput(scene: Scene, work: Path, repeats: int, progress=lambda m: None) -> dict:
    """Atom-steps per second of every engine on one scene and step, with and
    without the window (the best of ``repeats`` runs each; LAMMPS at least
    ``LAMMPS_PAIRS``); throughput counts the whole chain's atom-steps, so a
    window shows as speed. The runs go in pairs, plain then windowed, and the
    window's speedup is the median of the pairs' ratios: this machine's speed
    drifts by tens of per cent over minutes, which a ratio of two runs taken
    back to back cancels and a ratio of the two best runs need not. Beside them
    the bare compiled kernel (``kernel_limit``)."""
    windowed, full = make_plan(scene.replace(window=True)), make_plan(scene.replace(window=False))
    atom_steps = full.grains * full.steps
    engines = {"lammps": lambda pl: _lammps_once(pl, deck.TAILORED, work / "run")[0],
               **{f"reference_{scheme}": (lambda scheme: lambda pl: registry.get(scheme).run(
                   pl, guarded=False).wall_s)(scheme) for scheme in reference.SCHEMES},
               "reference_numpy": lambda pl: reference.run(pl, window=deck.deck_blocks(pl) or False,
                                                           guard=False, kernel="numpy").wall_s}
    out = {"grains": full.grains, "steps": full.steps, "timestep": full.dt,
           "window_atom_steps": windows.atom_steps(windows.blocks(windowed))}
    for name, once in engines.items():
        walls = {"plain": [], "window": []}
        pairs = 1 if name == "reference_numpy" else (
            max(repeats, LAMMPS_PAIRS) if name == "lammps" else repeats)
        for _ in range(pairs):
            walls["plain"].append(once(full))
            walls["window"].append(once(windowed))
        for kind, w in walls.items():
            out[f"{name}_{kind}_wall_s"] = min(w)
            out[f"{name}_{kind}_atom_steps_per_s"] = atom_steps / min(w)
        out[f"{name}_window_speedup"] = float(np.median(np.divide(walls["plain"],
                                                                   walls["window"])))
        progress(f"  {name:<20} {atom_steps / min(walls['plain']):.3g} atom-steps/s, window "
                 f"{out[f'{name}_window_speedup']:.2f}x")
    ref_full = reference.run(full, guard=False)
    ref_win = reference.run(windowed, window=deck.deck_blocks(windowed) or False, guard=False)
    out["window_max_abs_velocity_diff"] = float(np.abs(ref_full.trajectory.velocity
                                                       - ref_win.trajectory.velocity).max())
    out["kernel_limit"] = kernel_limit(full)
    return out


def batched(base: Scene, count: int) -> dict:
    """A sweep of impulses integrated one by one against one batch."""
    dt = make_plan(base).dt
    plans = [make_plan(base.replace(v_impulse=v, timestep=dt))
             for v in np.geomspace(1e-4, 1e-2, count)]
    t0 = time.perf_counter()
    single = [reference.run(pl) for pl in plans]
    t_single = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch = reference.run_batch(plans)
    t_batch = time.perf_counter() - t0
    same = all(np.array_equal(a.trajectory.velocity, b.trajectory.velocity)
               for a, b in zip(single, batch))
    atom_steps = sum(pl.grains * pl.steps for pl in plans)
    return {"scenes": count, "grains": plans[0].grains, "one_by_one_s": t_single,
            "batch_s": t_batch, "speedup": t_single / t_batch, "identical": same,
            "one_by_one_atom_steps_per_s": atom_steps / t_single,
            "batch_atom_steps_per_s": atom_steps / t_batch}


def mpi(work: Path, grains=MPI_GRAINS, steps: int = MPI_STEPS, progress=lambda m: None) -> list:
    """LAMMPS on 1 and 2 ranks (the lmp executable, both): wall times and the
    largest relative difference of the probe velocities."""
    rows = []
    for n in grains:
        s = Scene(grains=n)
        pl = make_plan(s.replace(duration=steps * make_plan(s).dt))
        walls, trajs = {}, {}
        for ranks in (1, 2):
            walls[ranks], trajs[ranks] = _lammps_once(pl, deck.TAILORED, work / f"mpi{ranks}", ranks)
        a, b = trajs[1], trajs[2]
        diff = float(np.abs(a.velocity - b.velocity).max() / np.abs(a.velocity).max())
        rows.append({"grains": n, "steps": pl.steps, "serial_s": walls[1], "mpi2_s": walls[2],
                     "speedup": walls[1] / walls[2], "max_rel_velocity_diff": diff})
        progress(f"  mpi {n:>6} grains: serial {walls[1]:.2f} s, 2 ranks {walls[2]:.2f} s, "
                 f"speedup {walls[1] / walls[2]:.2f}, max rel diff {diff:.1e}")
    return rows


# -- the whole benchmark ---------------------------------------------------

def _warm_up(work: Path):
    pl = make_plan(Scene(grains=100, duration=1.0))
    _lammps_once(pl, deck.TAILORED, work / "warm")
    reference.run(pl)


def run(out: Path, smoke: bool = False, repeats: int | None = None, scenes=None,
        with_mpi: bool = True, progress=print, verbose: bool = False) -> dict:
    out = store.check_writable(out, replace=True)
    table = SMOKE_SCENES if smoke else SCENES
    names = list(scenes or table)
    repeats = repeats or (1 if smoke else 2)
    points, budget_check = [], {}
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="granchain-bench-") as tmpdir:
        work = Path(tmpdir)
        _warm_up(work)
        results = {}
        for name in names:
            scene = Scene(**table[name])
            progress(f"{name}: {make_plan(scene).grains} grains, p = {scene.p:g}, "
                     f"v_i = {scene.v_impulse:g}")
            conv = converge(scene, progress if verbose else (lambda m: None),
                            threshold=SMOKE_CONVERGED if smoke else CONVERGED)
            grid = [Config("tailored"), Config("reference verlet", "verlet")] \
                if name == "default" else configs(scene, smoke)
            for cfg in grid:
                pl, wall, atom_steps, pk = run_config(scene, cfg, work, repeats)
                err = errors(pk, pl, conv)
                point = {"scene": name, "engine": cfg.family, "config": cfg.label,
                         "settings": cfg.settings(pl), "wall_s": wall,
                         "atom_steps": atom_steps, "atom_steps_per_s": atom_steps / wall,
                         "errors": err}
                if cfg.label == "tailored":
                    point["predicted"] = dict(pl.budget.predicted)
                    tol = pl.scene.tolerance
                    budget_check[name] = {"tolerance": tol, "measured_v_peak": err["v_peak"],
                                          "predicted": point["predicted"],
                                          "holds": err["v_peak"] <= tol}
                points.append(point)
                progress(f"  {cfg.label:<26} {wall:8.2f} s   v_peak {err['v_peak']:.2e}   "
                         f"t_arrival {err['t_arrival']:.2e}   exponents {err['exponent']:.1e}")
            results[name] = conv
        base_name = "default" if "default" in table else names[0]
        base = Scene(**table[base_name])
        conv = results.get(base_name) or converge(
            base, threshold=SMOKE_CONVERGED if smoke else CONVERGED)
        progress("savings: tailored against naive, then each saving alone")
        sav = savings(base, conv, work, repeats, progress,
                      naive_grains=2 * make_plan(base).grains if smoke else NAIVE_GRAINS)
        progress("throughput: every engine with and without the window")
        thr = throughput(base, work, repeats, progress)
        progress(f"  compiled kernel alone {thr['kernel_limit']['atom_steps_per_s']:.3g} atom-steps/s")
        bat = batched(Scene(grains=150 if smoke else 1000), 4 if smoke else 8)
        progress(f"batch of {bat['scenes']}: {bat['speedup']:.2f}x faster than one by one")
        mpi_rows = mpi(work, grains=(300,) if smoke else MPI_GRAINS,
                       steps=2000 if smoke else MPI_STEPS, progress=progress) if with_mpi else []
    summary = {
        "scenes": {n: Scene(**table[n]).inputs() for n in names},
        "repeats": repeats,
        "converged": {n: {"timestep": c.timestep, "last_change": c.change, "wall_s": c.wall_s,
                          "scheme": "yoshida4", "samples_per_period": CONVERGED_SAMPLES}
                      for n, c in results.items()},
        "work_precision": points,
        "budget_check": budget_check,
        "savings": sav,
        "tailored_vs_naive_speedup": sav["naive"]["wall_s"] / sav["tailored"]["wall_s"],
        "throughput": thr,
        "reference_vs_lammps_throughput": thr["reference_verlet_plain_atom_steps_per_s"]
                                          / thr["lammps_plain_atom_steps_per_s"],
        "lammps_window_speedup": thr["lammps_window_speedup"],
        "reference_window_speedup": thr["reference_verlet_window_speedup"],
        "batch": bat,
        "mpi": mpi_rows,
        "wall_s": time.perf_counter() - t_start,
    }
    with store.staging(out) as tmp:
        store.write_json(tmp / "summary.json", summary)
        store.write_csv(tmp / "work_precision.csv", _rows(points), COLUMNS)
        for name in names:
            plots.save(plots.work_precision([p for p in points if p["scene"] == name], name),
                       tmp / f"{name}.png")
        store.publish(tmp, out)
    return summary


COLUMNS = ("scene", "engine", "config", "wall_s", "atom_steps_per_s", "err_v_peak",
           "err_t_arrival", "err_exponent", "timestep", "sample_every", "settings")


def _rows(points):
    for p in points:
        yield {"scene": p["scene"], "engine": p["engine"], "config": p["config"],
               "wall_s": p["wall_s"], "atom_steps_per_s": p["atom_steps_per_s"],
               "err_v_peak": p["errors"]["v_peak"], "err_t_arrival": p["errors"]["t_arrival"],
               "err_exponent": p["errors"]["exponent"], "timestep": p["settings"]["timestep"],
               "sample_every": p["settings"]["sample_every"],
               "settings": json.dumps(p["settings"], sort_keys=True)}


# -- sweeps: the Dask local cluster against a process pool ---------------------------

DASK_GRID = {"p": (1.2, 1.5, 2.0), "v_impulse": (1e-3, 1e-2, 1e-1, 1.0), "grains": 1000}
SMOKE_DASK_GRID = {"p": (1.5,), "v_impulse": (1e-3, 1e-2), "grains": 200}


def _pool_sweep(scenes, folder: Path, slots: int) -> float:
    """The grid through a ``ProcessPoolExecutor`` of ``slots`` spawned processes, each
    scene running LAMMPS and the reference at once (the way sweeps ran before
    Dask): the wall time."""
    import concurrent.futures as cf
    import multiprocessing
    from . import run as one_run
    t0 = time.perf_counter()
    with cf.ProcessPoolExecutor(max_workers=slots,
                                mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = [pool.submit(one_run.run_scene, s, folder / f"s{i}", keep_dumps=False)
                   for i, s in enumerate(scenes)]
        statuses = [f.result().status for f in futures]
    if set(statuses) != {"ok"}:
        raise RuntimeError(f"the process pool's scenes ended {statuses}")
    return time.perf_counter() - t0


def dask_against_pool(out: Path, smoke: bool = False, repeats: int | None = None,
                      progress=print) -> dict:
    """The same grid through the default local Dask cluster (one slot per usable
    core, the engines one after the other) and through the process pool it
    replaced, alternately ``repeats`` times each (the machine is noisy: the best
    of each is kept); ``out`` gets summary.json and README.md."""
    from . import cluster, sweep
    out = store.check_writable(out, replace=True)
    grid = SMOKE_DASK_GRID if smoke else DASK_GRID
    base = Scene(grains=grid["grains"])
    scenes = sweep.expand(base, {"p": list(grid["p"]), "v_impulse": list(grid["v_impulse"])})
    slots = cluster.usable_cores()
    repeats = repeats or (1 if smoke else 2)
    pools, dasks = [], []
    for k in range(repeats):
        with tempfile.TemporaryDirectory(prefix="granchain-dask-") as tmpdir:
            work = Path(tmpdir)
            progress(f"process pool: {len(scenes)} scenes of {grid['grains']} grains, "
                     f"{slots} processes")
            pools.append(_pool_sweep(scenes, work / "pool", slots))
            progress(f"  {pools[-1]:.1f} s")
            progress(f"Dask local cluster: the same scenes, {slots} slots")
            t0 = time.perf_counter()
            result = sweep.run(scenes, work / "dask", quiet=True)
            dasks.append(time.perf_counter() - t0)
            progress(f"  {dasks[-1]:.1f} s")
            if result.failures:
                raise RuntimeError(f"Dask's scenes failed: {result.failures}")
    pool_s, dask_s = min(pools), min(dasks)
    summary = {"grid": {k: list(v) if isinstance(v, tuple) else v for k, v in grid.items()},
               "scenes": len(scenes), "slots": slots, "repeats": repeats, "pool_s": pool_s,
               "dask_s": dask_s, "pool_runs_s": pools, "dask_runs_s": dasks,
               "dask_over_pool": dask_s / pool_s,
               "pool": "ProcessPoolExecutor, spawned processes, one per core, each scene running "
                       "LAMMPS and the reference at once (two threads)",
               "dask": "distributed.LocalCluster, one worker process per usable core, one thread, "
                       "each scene running the reference and then LAMMPS",
               "includes": "starting the processes or the cluster, and every scene's run to its "
                           "published folder"}
    lines = ["# Sweeps: the Dask local cluster against a process pool", "",
             "Written by `granchain bench --dask`; the figures are in `summary.json`.", "",
             f"The same {len(scenes)} scenes ({grid['grains']} grains; p = "
             f"{', '.join(f'{p:g}' for p in grid['p'])}; v_i = "
             f"{', '.join(f'{v:g}' for v in grid['v_impulse'])}), one way after the other, "
             f"{repeats} times each, best kept, on {slots} usable cores:", "",
             "| engine | wall time | |", "|---|---|---|",
             f"| process pool, {slots} processes, two engines at once in each | {pool_s:.1f} s | |",
             f"| Dask local cluster, {slots} slots, one engine at a time | {dask_s:.1f} s | "
             f"{dask_s / pool_s:.2f} of the pool's |", ""]
    with store.staging(out) as tmp:
        store.write_json(tmp / "summary.json", summary)
        store.write_atomic(tmp / "README.md", "\n".join(lines))
        store.publish(tmp, out)
    return summary
