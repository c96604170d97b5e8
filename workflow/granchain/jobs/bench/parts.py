"""The parts of the benchmark beside the grid: the tailored deck against a naive
one, throughput of every engine with and without the window, batching, MPI."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from .grid import Converged, errors, peaks_of
from ...engines import registry
from ...engines.lammps.style import TAILORED, Style
from ...engines.reference import kernels
from ...engines.reference.spec import SCHEMES
from ...model import window as windows
from ...model.plan import Plan, plan as make_plan
from ...model.scene import Scene

NAIVE_GRAINS = 5000        # the naive deck's fixed chain
NAIVE_STEP = 1e-4          # and its fixed step
NAIVE_THERMO = 10
NAIVE_DUMP_SAMPLES = 10    # the naive deck dumps every grain every 10th probe sample
MPI_GRAINS = (1000, 3000, 10000, 30000)
MPI_STEPS = 20000


def naive_scene(scene: Scene, grains: int = NAIVE_GRAINS) -> Scene:
    """The same measurement without planning: a fixed long chain, a fixed small
    step, a run until the wave reaches the floor."""
    base = make_plan(scene)
    long = scene.replace(grains=max(grains, base.grains), depth=base.schedule.measured_depth)
    lp = make_plan(long)
    return long.replace(timestep=min(NAIVE_STEP, base.dt),
                        duration=lp.travel.travel_time(lp.grains))


def lammps_once(plan: Plan, style: Style, folder: Path, ranks: int = 0):
    """Run the deck in ``folder``; (LAMMPS wall time, trajectory). ranks 0: in-process."""
    res = registry.lammps(ranks).run(plan, folder, style)
    return res.wall_s, res.trajectory


def _naive_style(plan: Plan, *only: str, points: int = Style.generous_points) -> Style:
    """The naive deck's extras (all of them, or only those named): energy every
    NAIVE_THERMO steps, every grain dumped at the probes' cadence, a rebuild
    check every step, the generous table (of ``points`` knots)."""
    fields = dict(neighbor_check=True, thermo_every=NAIVE_THERMO,
                  full_dump_every=NAIVE_DUMP_SAMPLES * plan.budget.sample_every,
                  generous_table=True)
    chosen = {k: v for k, v in fields.items() if not only or k in only}
    if chosen.get("generous_table"):
        chosen["generous_points"] = points
    return Style(**chosen)


def savings(scene: Scene, conv: Converged, work: Path, repeats: int, progress,
            naive_grains: int = NAIVE_GRAINS,
            generous_points: int = Style.generous_points, naive_repeats: int = 1) -> dict:
    """The tailored deck against the naive one (timed ``naive_repeats`` times,
    once by default: it is long), and each saving on its own, each the best of
    ``repeats`` runs; the naive deck's generous table has ``generous_points`` knots."""
    tailored = make_plan(scene)
    naive = make_plan(naive_scene(scene, naive_grains))
    sc = tailored.schedule
    cases = {
        "tailored": (tailored, TAILORED),
        "naive": (naive, _naive_style(naive, points=generous_points)),
        "chain length": (make_plan(scene.replace(grains=naive.grains, depth=sc.measured_depth,
                                                 duration=sc.run_time)), TAILORED),
        "run length": (make_plan(scene.replace(duration=max(
            sc.run_time, tailored.travel.travel_time(tailored.grains)))), TAILORED),
        "time step": (make_plan(scene.replace(timestep=naive.dt)), TAILORED),
        "dumps": (tailored, _naive_style(tailored, "full_dump_every")),
        "thermo": (tailored, _naive_style(tailored, "thermo_every")),
        "neighbour list": (tailored, _naive_style(tailored, "neighbor_check")),
        "table": (tailored, _naive_style(tailored, "generous_table", points=generous_points)),
    }
    out = {}
    for name, (pl, style) in cases.items():
        walls = []
        for _ in range(naive_repeats if name == "naive" else repeats):
            wall, traj = lammps_once(pl, style, work / "run")
            walls.append(wall)
        err = errors(peaks_of(traj, pl), pl, conv)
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
    state = registry.get("verlet").state(plan, "compiled")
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
    engines = {"lammps": lambda pl: lammps_once(pl, TAILORED, work / "run")[0],
               **{f"reference_{scheme}": (lambda scheme: lambda pl: registry.get(scheme).run(
                   pl, guarded=False).wall_s)(scheme) for scheme in SCHEMES},
               "reference_numpy": lambda pl: registry.reference().run(
                   pl, guarded=False, kernel="numpy").wall_s}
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
    ref_full = registry.reference().run(full, window=False, guarded=False)
    ref_win = registry.reference().run(windowed, guarded=False)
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
    single = [registry.reference().run(pl, window=False) for pl in plans]
    t_single = time.perf_counter() - t0
    t0 = time.perf_counter()
    batch = registry.reference().run_batch(plans)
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
            walls[ranks], trajs[ranks] = lammps_once(pl, TAILORED, work / f"mpi{ranks}", ranks)
        a, b = trajs[1], trajs[2]
        diff = float(np.abs(a.velocity - b.velocity).max() / np.abs(a.velocity).max())
        rows.append({"grains": n, "steps": pl.steps, "serial_s": walls[1], "mpi2_s": walls[2],
                     "speedup": walls[1] / walls[2], "max_rel_velocity_diff": diff})
        progress(f"  mpi {n:>6} grains: serial {walls[1]:.2f} s, 2 ranks {walls[2]:.2f} s, "
                 f"speedup {walls[1] / walls[2]:.2f}, max rel diff {diff:.1e}")
    return rows
