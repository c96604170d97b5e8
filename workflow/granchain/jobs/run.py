"""One scene end to end: plan, deck, engines, cross-check, measure, fit, record, plot, publish.

``run_scene(scene, out)`` builds the run in a staging folder beside ``out``
and publishes it by one exchange of names, its files fsynced and listed with
their hashes in ``manifest.json`` first (``store.publish``), so a folder under
its own name is always a whole run; it returns the run's :class:`~granchain.record.RunRecord`. With the LAMMPS
engine the reference integrator runs at the same time on the other core
(LAMMPS releases the GIL while it runs), and this core reads the dumps of
LAMMPS's finished segments meanwhile. A run whose cross-check fails is still
published, as ``<out>.failed`` with status ``crosscheck_failed``; a run that
blows up (``unstable``) or that LAMMPS fails (``engine_error``) is recorded
there too, with its cause and no measurements. ``out`` keeps the previous
result in every one of those cases.
"""

from __future__ import annotations

import math
import platform
import resource
import subprocess
import threading
import time
from pathlib import Path

import numpy as np

from .. import __version__, plots, record, store
from ..analysis import crosscheck, fits, observables
from ..engines import deck, guard, lammps, reference, registry
from ..engines.dumps import SegmentReader
from ..errors import EngineError, InputError, StabilityError
from ..model import theory
from ..model.plan import Plan, plan as make_plan
from ..model.scene import Scene

FILES = {
    "scene": "scene.json", "probes": "probes.npz", "snapshots": "snapshots.npz",
    "peaks": "peaks.csv", "fit": "fit.json",
    "crosscheck": "crosscheck.json", "log": deck.LOG, "snapshots_png": "snapshots.png",
    "peaks_png": "peaks.png", "deck": deck.INPUT, "record": record.FILE,
    "manifest": store.MANIFEST,
}
WRITTEN_LAST = ("record", "manifest")   # made after the list of files is taken
FAILED = ".failed"       # suffix of the folder a failed run is published to


def git_commit() -> str | None:
    """The commit of the code that runs (``-dirty`` with uncommitted changes), if in git."""
    try:
        here = Path(__file__).resolve().parent
        res = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5)
        if res.returncode == 0:
            dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                                   cwd=here, capture_output=True, text=True, timeout=5).stdout.strip()
            return res.stdout.strip() + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return None


def versions(lammps_version: str | None) -> dict:
    v = {"granchain": __version__, "python": platform.python_version(), "numpy": np.__version__}
    try:
        import MDAnalysis
        v["MDAnalysis"] = MDAnalysis.__version__
    except ImportError:
        pass
    if lammps_version:
        v["lammps"] = lammps_version
    return v


def peak_memory_mb() -> float:
    """Largest resident set of this process so far (LAMMPS runs inside it), in MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _warm_up():
    """Import what post-processing needs and draw once, while LAMMPS runs:
    this core is otherwise idle then."""
    import MDAnalysis.coordinates.LAMMPS  # noqa: F401
    plots.warm_up()


def _lammps_failure(plan: Plan, folder: Path, exc: EngineError) -> EngineError:
    """LAMMPS's error as the workflow reports it: a blow-up (an overlap past
    the table, atoms lost) becomes a StabilityError that suggests a step."""
    if not guard.lammps_blowup(exc):
        return exc
    steps = lammps.read_log(folder / deck.LOG)[0] if (folder / deck.LOG).exists() else []
    after = f" (after step {int(steps[-1])}, the last energy record)" if len(steps) else ""
    return StabilityError("LAMMPS", f"the dynamics blew up{after}: {str(exc).removeprefix('LAMMPS: ')}",
                          None, guard.suggested_timestep(plan, plan.dt))


def _run_engines(plan: Plan, lay: deck.Layout, folder: Path, progress, concurrent: bool = True):
    """LAMMPS in a thread, the reference here; both at once (``concurrent``: two
    cores), or the reference first and then LAMMPS (one core, as a sweep's slot
    has). While LAMMPS runs, this thread reads the dumps of its finished
    segments. Either engine blowing up raises StabilityError, once LAMMPS has stopped.
    Returns the reference's run, LAMMPS's trajectory (None without LAMMPS),
    LAMMPS's wall time and version, and its energy record."""
    outcome = {}
    with_lammps = plan.scene.engine == "lammps"

    def lammps_job():
        try:
            outcome["engine_s"], outcome["version"] = lammps.run_deck(folder, deck.INPUT, deck.LOG)
        except BaseException as exc:   # re-raised in the caller's thread
            outcome["error"] = exc

    thread = reader = None
    failure = None

    def reference_job():
        nonlocal failure
        try:
            result = registry.get(registry.REFERENCE).run(plan)
            _warm_up()
            return result
        except StabilityError as exc:
            failure = exc

    progress(f"{'LAMMPS and the reference' if with_lammps else 'reference'}: "
             f"{plan.grains} grains, {plan.steps} steps of {plan.dt:.3g}")
    ref = None if concurrent or not with_lammps else reference_job()
    if with_lammps and failure is None:
        thread = threading.Thread(target=lammps_job, name="lammps", daemon=True)
        thread.start()
        reader = SegmentReader(plan, folder)
    if ref is None and failure is None:
        ref = reference_job()
    traj = energy_record = None
    if thread is not None:
        while thread.is_alive():
            thread.join(0.02)
            if "error" not in outcome and failure is None:
                try:
                    reader.poll()
                except EngineError as exc:   # judged once LAMMPS has stopped
                    failure = exc
        if isinstance(outcome.get("error"), EngineError):
            raise _lammps_failure(plan, folder, outcome["error"])
        if "error" in outcome:
            raise outcome["error"]
    if failure is not None:
        raise failure
    if thread is not None:
        if plan.scene.pair == "granular":
            energy_record = {"status": "not recorded", "max_rel_error": None,
                             "reason": "pair granular tallies no contact energy"}
        else:
            energy_record = guard.check_lammps_energy(plan, lay.table_length,
                                                      *lammps.read_log(folder / deck.LOG),
                                                      reference_error=ref.energy_error)
        progress("reading the last dumps")
        traj = reader.finish()
    return ref, traj, outcome.get("engine_s", 0.0), outcome.get("version"), energy_record


def units_record(plan: Plan) -> dict:
    """The unit of every output (``scene.json`` ``units``): SI for a physical
    scene, the run's program units otherwise, with their scales."""
    u = plan.statics.units
    si = u.system == "si"
    unit = {"time": "s" if si else "program time", "velocity": "m/s" if si else "program velocity",
            "length": "m" if si else "program length", "force": "N" if si else "program force"}
    return {**u.record(),
            "derived": "the run's own units above (scene.json derived: steps, time step, overlaps)",
            "columns": {
        "probes.npz": {"time": unit["time"], "grain": "grain number (0 is a striker)",
                       "velocity": unit["velocity"], "displacement": unit["length"],
                       **({"force": unit["force"]} if plan.scene.forces else {})},
        "snapshots.npz": {"time": unit["time"], "velocity": unit["velocity"]},
        "peaks.csv": {"grain": "grain number", "depth": "grains", "v_peak": unit["velocity"],
                      "t_peak": unit["time"], "a_peak": unit["length"], "t_arrival": unit["time"],
                      "rise_time": unit["time"], "speed": f"grains per {unit['time']}",
                      "width": "grains", "v_peak2": unit["velocity"], "a_peak2": unit["length"]},
        "fit.json": {"exponent": "of depth in grains", "prefactor": "the quantity's unit"},
        "crosscheck.json": {"max_abs_v": unit["velocity"], "max_abs_dv": unit["velocity"],
                            "noise_floor": unit["velocity"], "others": "relative"}}}


def _impulse_velocity(plan: Plan) -> float:
    """The first grain's velocity at t = 0 in the output's units."""
    u = plan.statics.units
    return plan.statics.velocity * (u.velocity if u.system == "si" else 1.0)


def _analyse(plan: Plan, lay: deck.Layout, tmp: Path, ref, traj, progress,
             accepted: dict | None = None):
    """The cross-check (in the run's units), then peaks, fits and both figures
    (in the output's units). ``accepted``: the precision the caller accepted
    and the one predicted, recorded beside the verdict."""
    traj = ref.trajectory if traj is None else traj
    if plan.scene.engine == "lammps":
        check = crosscheck.compare(traj, ref.trajectory, plan.statics.velocity,
                                   plan.budget.crosscheck_tolerance,
                                   crosscheck.rounding_floor(plan, lay))
        check = crosscheck.in_units(check, plan.statics.units)
        if accepted is not None:
            check.update(accepted)
            if check["status"] == "passed":
                # the plan predicted a floor beyond the tolerance: a run allowed
                # only by accepting that precision is never "passed"
                check["status"] = "unresolved"
                check.setdefault("reason", "run with an accepted precision beyond the tolerance")
    else:
        check = {"status": "not run", "max_rel_velocity_diff": None,
                 "reason": "engine is the reference integrator"}
    u = plan.statics.units
    traj = traj.in_units(u)
    label = "SI" if u.system == "si" else "program units"
    v0 = _impulse_velocity(plan)
    plots.save(plots.snapshots(traj.snapshot_time, traj.snapshot_velocity, plan.scene, units=label,
                               first_grain=plan.statics.first_grain), tmp / FILES["snapshots_png"])
    peaks = observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement, v0)
    progress("fits and plots")
    # Fig. 2 needs velocity and displacement fits only (milliseconds; refitted with widths below)
    plots.save(plots.peaks(peaks, fits.fit_peaks(peaks, plan), plan.scene, units=label),
               tmp / FILES["peaks_png"])
    peaks = observables.with_widths(peaks, *observables.snapshot_widths(
        traj.snapshot_velocity, v0, plan.statics.first_grain))
    return traj, peaks, check


def _record_failure(plan: Plan, lay, tmp: Path, out: Path, exc: EngineError,
                    t_start: float) -> record.RunRecord:
    """Publish a run that failed as ``<out>.failed``: its deck, LAMMPS's log and
    a scene.json marked with the failure and its cause; no dumps and nothing
    measured, so nothing in it reads as a result."""
    for dump in tmp.glob("*.dump"):
        dump.unlink()
    target = out.with_name(out.name + FAILED)
    status = "unstable" if isinstance(exc, StabilityError) else "engine_error"
    kind = exc.record() if isinstance(exc, StabilityError) else {"kind": "engine error"}
    failure = {**kind, "message": f"{exc}; recorded in {target}, and {out} is untouched"}
    derived = record.derived(plan, lay)
    timings = {"total_s": time.perf_counter() - t_start}
    store.write_json(tmp / FILES["scene"], {
        "status": status, "failure": failure,
        "inputs": plan.scene.inputs(), "derived": derived, "units": units_record(plan),
        "versions": versions(None),
        "git_commit": git_commit(), "timings": timings,
    })
    rec = record.RunRecord(status=status, out=target, inputs=plan.scene.inputs(), derived=derived,
                           timings=timings, failure=failure,
                           files={k: str(target / v) for k, v in FILES.items()
                                  if (tmp / v).exists() or k in WRITTEN_LAST})
    rec.write(tmp)
    store.publish(tmp, target)
    return rec


def check_precision(plan: Plan, lay: deck.Layout, accept_precision: float | None = None):
    """Refuse (InputError) a LAMMPS run whose cross-check could not fail at its
    tolerance (``crosscheck.refuse_unresolvable``); for a run allowed only by
    ``accept_precision``, what its verdict records of that (else None)."""
    if accept_precision is not None:
        ok = (isinstance(accept_precision, (int, float)) and not isinstance(accept_precision, bool)
              and math.isfinite(accept_precision) and accept_precision > 0)
        if not ok:
            raise InputError("accept_precision", accept_precision, "expected a number > 0, the "
                             "relative precision accepted of the cross-check")
    predicted = crosscheck.refuse_unresolvable(plan, lay, accept_precision)
    if predicted is None or predicted <= plan.budget.crosscheck_tolerance:
        return None
    return {"accepted_precision": float(accept_precision), "predicted_resolution": predicted}


def run_scene(scene: Scene | Plan, out, progress=lambda msg: None,
              keep_dumps: bool = True, concurrent: bool = True,
              accept_precision: float | None = None) -> record.RunRecord:
    """Run ``scene`` (or its plan) into the folder ``out``, replaced only by a
    complete run that passed; returns the run's record, whatever its status
    (see the module). ``keep_dumps=False`` deletes LAMMPS's raw dumps once they
    are read; ``concurrent=False`` runs the two engines one after the other.

    A LAMMPS run whose cross-check is predicted not to resolve its tolerance
    (``crosscheck.refuse_unresolvable``) raises InputError before anything is
    written, unless ``accept_precision`` is at least the predicted resolution:
    the run then goes ahead and its cross-check is ``unresolved``, never
    ``passed``."""
    t_start = time.perf_counter()
    plan = scene if isinstance(scene, Plan) else make_plan(scene)
    scene = plan.scene
    lay = deck.layout(plan)
    accepted = check_precision(plan, lay, accept_precision)
    out = store.check_writable(out, replace=True)
    sc = plan.schedule
    if sc.run_time > sc.echo_time:
        progress(f"warning: the floor's echo reaches grain {sc.measured_depth} at "
                 f"t = {sc.echo_time:.3g}, before the run's end")
    with store.staging(out) as tmp:
        deck.write(plan, tmp, lay=lay)
        try:
            ref, traj, engine_s, lammps_version, lammps_energy = _run_engines(
                plan, lay, tmp, progress, concurrent)
            traj, peaks, check = _analyse(plan, lay, tmp, ref, traj, progress, accepted)
        except EngineError as exc:
            return _record_failure(plan, lay, tmp, out, exc, t_start)
        fitted = fits.fit_peaks(peaks, plan)
        th = theory.weak_exponents(scene.p)
        passed = check["status"] != "failed"
        status = "ok" if passed else "crosscheck_failed"
        derived = record.derived(plan, lay)

        store.save_npz(tmp / FILES["probes"], traj.probes_npz())
        store.save_npz(tmp / FILES["snapshots"], traj.snapshots_npz())
        store.write_csv(tmp / FILES["peaks"], peaks.rows(), observables.COLUMNS)
        store.write_json(tmp / FILES["fit"], {
            "status": "ok" if passed else "failed",
            "fit_range_requested": list(fits.default_range(plan)),
            "range_shift_factor": fits.SHIFT, "exponents": fitted, "theory_weak": th,
            "definitions": observables.__doc__.strip(),
        })
        store.write_json(tmp / FILES["crosscheck"], check)
        total = time.perf_counter() - t_start
        # overhead: what the user waits for beyond the slower engine (the two run at once)
        timings = {"engine_s": engine_s, "reference_s": ref.wall_s,
                   "overhead_s": total - max(engine_s, ref.wall_s), "total_s": total,
                   "peak_memory_mb": peak_memory_mb()}
        store.write_json(tmp / FILES["scene"], {
            "status": status, "inputs": scene.inputs(), "derived": derived,
            "units": units_record(plan),
            "versions": versions(lammps_version), "git_commit": git_commit(),
            "timings": timings,
            "reference": {"steps": plan.steps,
                          "force_evaluations": reference.SCHEMES[registry.REFERENCE] * plan.steps + 1},
            "energy": {"threshold": guard.ENERGY_THRESHOLD,
                       "reference_max_rel_error": ref.energy_error, "lammps": lammps_energy},
        })
        target = out if passed else out.with_name(out.name + FAILED)
        failure = None
        if not passed:
            detail = check.get("reason") or (
                f"LAMMPS and the reference differ by {check.get('max_rel_velocity_diff')} "
                f"(relative velocity, grain {check.get('worst_grain')}), beyond the tolerance "
                f"{plan.budget.crosscheck_tolerance:g}")
            failure = {"kind": "crosscheck failed",
                       "message": f"cross-check failed: {detail}; the run is in {target}, "
                                  f"marked failed, and {out} keeps the previous result"}
        rec = record.RunRecord(
            status=status, out=target, inputs=scene.inputs(), derived=derived,
            exponents={q: (None if f is None else
                           {k: f[k] for k in ("exponent", "stderr", "systematic", "fit_range")})
                       for q, f in fitted.items()},
            theory_weak=th,
            crosscheck={k: check.get(k) for k in ("status", "max_rel_velocity_diff", "tolerance",
                                                  "resolution", *(accepted or {}))},
            timings=timings,
            files={k: str(target / v) for k, v in FILES.items()
                   if (tmp / v).exists() or k in WRITTEN_LAST},
            failure=failure, probes=traj.probes_npz())
        rec.write(tmp)
        if not keep_dumps:
            for dump in tmp.glob("*.dump"):
                dump.unlink()
        store.publish(tmp, target)
    return rec
