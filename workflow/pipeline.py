"""One scene end to end: deck, engine, dumps, cross-check, peaks, fits, plots.

``run_scene(scene, out)`` builds the run in a staging folder beside ``out``
and publishes it by rename, so a folder under its own name is always a whole
run. With the LAMMPS engine the reference integrator runs at the same time on
the other core (LAMMPS releases the GIL while it runs), and the run fails with
:class:`CrossCheckError` when the two disagree beyond the scene's tolerance;
that run is still published, marked ``failed``, for inspection. Both engines
are guarded (``guard``): a run that blows up stops with
:class:`StabilityError`, which names the cause and suggests a step, and is
recorded as ``<out>.failed`` with no measurements in it.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import platform
import subprocess
import threading
import time
from pathlib import Path

import numpy as np

from . import (__version__, crosscheck, deck, energy, engine, fits, guard, observables, reference,
               store, theory)
from .errors import CrossCheckError, EngineError, StabilityError
from .scene import Scene

FILES = {
    "scene": "scene.json", "probes": "probes.npz", "snapshots": "snapshots.npz",
    "peaks": "peaks.csv", "fit": "fit.json",
    "crosscheck": "crosscheck.json", "log": deck.LOG, "snapshots_png": "snapshots.png",
    "peaks_png": "peaks.png", "deck": deck.INPUT,
}


@dataclasses.dataclass
class RunResult:
    status: str
    out: Path
    summary: dict


def _git_commit() -> str | None:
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


def _versions(lammps_version: str | None) -> dict:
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
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _warm_up():
    """Import what post-processing needs and draw once, while LAMMPS runs:
    this core is otherwise idle then."""
    import MDAnalysis.coordinates.LAMMPS  # noqa: F401
    from . import plots
    plots.warm_up()


def _in_child(fn, *args):
    """Start ``fn(*args)`` in a forked process; return a function that waits for
    its value (or re-raises its error). Post-processing uses the second core."""
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)

    def target():
        try:
            send.send(("ok", fn(*args)))
        except BaseException as exc:
            send.send(("error", exc))

    proc = ctx.Process(target=target, daemon=True)
    proc.start()
    send.close()

    def result():
        try:
            kind, value = recv.recv()
        except EOFError:
            raise RuntimeError(f"the child process running {fn.__name__} died") from None
        finally:
            proc.join()
        if kind == "error":
            raise value
        return value
    return result


def _draw_snapshots(times, velocity, scene: Scene, png: Path) -> None:
    from . import plots
    plots.save(plots.snapshots(times, velocity, scene), png)


class _SegmentReader:
    """Reads each finished segment's dumps while LAMMPS computes the next one.

    Segment k's files are closed (undump) before segment k + 1 creates its
    probe dump, so that file's existence says segment k is complete.
    """

    def __init__(self, scene: Scene, folder: Path):
        self.scene, self.folder = scene, folder
        self.count = len(scene.segment_ends)
        self.probes, self.snapshots = [], []

    def _read_next(self):
        from . import dumps   # MDAnalysis is imported only when a dump is read
        k = len(self.probes)
        self.probes.append(dumps.read_probe_segment(self.folder, self.scene, k))
        self.snapshots.append(dumps.read_snapshot_segment(self.folder, self.scene, k))

    def poll(self):
        while (len(self.probes) < self.count - 1 and
               (self.folder / deck.PROBE_DUMP.format(k=len(self.probes) + 1)).exists()):
            self._read_next()

    def finish(self):
        from . import dumps
        while len(self.probes) < self.count:
            self._read_next()
        return dumps.join(self.probes), dumps.join(self.snapshots)


def _lammps_failure(scene: Scene, folder: Path, exc: EngineError) -> EngineError:
    """LAMMPS's error as the workflow reports it: a blow-up (an overlap past
    the table, atoms lost) becomes a StabilityError that suggests a step."""
    if not guard.lammps_blowup(exc):
        return exc
    steps = energy.read_log(folder / deck.LOG)[0] if (folder / deck.LOG).exists() else []
    after = f" (after step {int(steps[-1])}, the last energy record)" if len(steps) else ""
    return StabilityError("LAMMPS", f"the dynamics blew up{after}: {str(exc).removeprefix('LAMMPS: ')}",
                          None, guard.suggested_timestep(scene, scene.dt))


def _run_engines(scene: Scene, folder: Path, progress):
    """LAMMPS in a thread, the reference here; both at once. Then, while LAMMPS
    still runs, this core reads the dumps of its finished segments. Either
    engine blowing up raises StabilityError, once LAMMPS has stopped."""
    outcome = {}

    def lammps_job():
        try:
            outcome["engine_s"], outcome["version"] = engine.run_lammps(folder, deck.INPUT, deck.LOG)
        except BaseException as exc:   # re-raised in the caller's thread
            outcome["error"] = exc

    thread = reader = None
    if scene.engine == "lammps":
        thread = threading.Thread(target=lammps_job, name="lammps", daemon=True)
        thread.start()
        reader = _SegmentReader(scene, folder)
    progress(f"{'LAMMPS and the reference' if thread else 'reference'}: "
             f"{scene.grains} grains, {scene.steps} steps of {scene.dt:.3g}")
    failure = None
    try:
        ref = reference.run(scene)
        _warm_up()
    except StabilityError as exc:
        failure = exc
    energy_record = None
    if thread is not None:
        while thread.is_alive():
            thread.join(0.02)
            if "error" not in outcome and failure is None:
                try:
                    reader.poll()
                except EngineError as exc:   # judged once LAMMPS has stopped
                    failure = exc
        if isinstance(outcome.get("error"), EngineError):
            raise _lammps_failure(scene, folder, outcome["error"])
        if "error" in outcome:
            raise outcome["error"]
    if failure is not None:
        raise failure
    if thread is not None:
        energy_record = guard.check_lammps_energy(scene, *energy.read_log(folder / deck.LOG),
                                                  reference_error=ref.energy_error)
    return ref, reader, outcome.get("engine_s", 0.0), outcome.get("version"), energy_record


def _analyse(scene: Scene, tmp: Path, ref, reader, progress):
    """The run's trajectory, peaks and cross-check; both figures drawn on the way
    (Fig. 1 in a child process while this one draws Fig. 2)."""
    from . import dumps, plots
    if reader is not None:
        progress("reading the last dumps")
        traj = dumps.trajectory(scene, *reader.finish())
    else:
        traj = ref.trajectory
    fig1 = _in_child(_draw_snapshots, traj.snapshot_time, traj.snapshot_velocity, scene,
                     tmp / FILES["snapshots_png"])
    peaks = observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement,
                                       scene.v_impulse)
    progress("fits and plots")
    # Fig. 2 needs velocity and displacement fits only (milliseconds; refitted with widths below)
    plots.save(plots.peaks(peaks, fits.fit_peaks(peaks, scene), scene), tmp / FILES["peaks_png"])
    peaks = observables.with_widths(peaks, *observables.snapshot_widths(traj.snapshot_velocity,
                                                                       scene.v_impulse))
    if reader is not None:
        check = crosscheck.compare(traj, ref.trajectory, scene.v_impulse,
                                   scene.check_tolerance, crosscheck.rounding_floor(scene))
    else:
        check = {"status": "not run", "max_rel_velocity_diff": None,
                 "reason": "engine is the reference integrator"}
    fig1()
    return traj, peaks, check


def _record_failure(scene: Scene, tmp: Path, out: Path, exc: EngineError, t_start: float) -> Path:
    """Publish a run that failed as ``<out>.failed``: its deck, LAMMPS's log and
    a scene.json marked failed with the cause; no dumps and nothing measured,
    so nothing in it reads as a result."""
    for dump in tmp.glob("*.dump"):
        dump.unlink()
    failure = exc.record() if isinstance(exc, StabilityError) else {"kind": "engine error"}
    store.write_json(tmp / FILES["scene"], {
        "status": "failed", "failure": {**failure, "message": str(exc)},
        "inputs": scene.inputs(), "derived": scene.derived(), "versions": _versions(None),
        "git_commit": _git_commit(), "timings": {"total_s": time.perf_counter() - t_start},
    })
    target = out.with_name(out.name + ".failed")
    store.publish(tmp, target)
    return target


def run_scene(scene: Scene, out, progress=lambda msg: None, keep_dumps: bool = True) -> RunResult:
    """Run ``scene`` into the folder ``out`` (replaced only by a complete run).
    A run that fails its cross-check goes to ``<out>.failed`` instead, marked
    failed, and ``out`` keeps the previous result; so does a run that blows up
    (StabilityError) or that LAMMPS fails (EngineError), with its cause and no
    measurements. ``keep_dumps=False`` deletes
    LAMMPS's raw dumps once they are read."""
    t_start = time.perf_counter()
    out = store.check_writable(out, replace=True)
    if scene.run_time > scene.echo_time(scene.measured_depth):
        progress(f"warning: the floor's echo reaches grain {scene.measured_depth} at "
                 f"t = {scene.echo_time(scene.measured_depth):.3g}, before the run's end")
    with store.staging(out) as tmp:
        for name, text in deck.build(scene).items():
            (tmp / name).write_text(text)
        try:
            ref, reader, engine_s, lammps_version, lammps_energy = _run_engines(scene, tmp, progress)
            traj, peaks, check = _analyse(scene, tmp, ref, reader, progress)
        except EngineError as exc:
            failed = _record_failure(scene, tmp, out, exc, t_start)
            exc.args = (f"{exc}; recorded in {failed}, and {out} is untouched",)
            raise
        fitted = fits.fit_peaks(peaks, scene)
        th = theory.weak_exponents(scene.p)
        status = "failed" if check["status"] == "failed" else "ok"

        store.save_npz(tmp / FILES["probes"], traj.probes_npz())
        store.save_npz(tmp / FILES["snapshots"], traj.snapshots_npz())
        store.write_csv(tmp / FILES["peaks"], peaks.rows(), observables.COLUMNS)
        store.write_json(tmp / FILES["fit"], {
            "status": status, "fit_range_requested": list(fits.default_range(scene)),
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
            "status": status, "inputs": scene.inputs(), "derived": scene.derived(),
            "versions": _versions(lammps_version), "git_commit": _git_commit(),
            "timings": timings,
            "reference": {"steps": ref.steps, "force_evaluations": ref.force_evaluations},
            "energy": {"threshold": guard.ENERGY_THRESHOLD,
                       "reference_max_rel_error": ref.energy_error, "lammps": lammps_energy},
        })
        target = out if status == "ok" else out.with_name(out.name + ".failed")
        files = {k: str(target / v) for k, v in FILES.items() if (tmp / v).exists()}
        if not keep_dumps:
            for dump in tmp.glob("*.dump"):
                dump.unlink()
        store.publish(tmp, target)
    summary = {
        "status": status,
        "scene": {**scene.inputs(), "derived": scene.derived()},
        "exponents": {q: (None if f is None else
                          {k: f[k] for k in ("exponent", "stderr", "systematic", "fit_range")})
                      for q, f in fitted.items()},
        "theory_weak": th,
        "crosscheck": {k: check.get(k) for k in ("status", "max_rel_velocity_diff", "tolerance",
                                                 "resolution")},
        "timings": timings,
        "files": files,
    }
    if status == "failed":
        detail = check.get("reason") or (
            f"LAMMPS and the reference differ by {check.get('max_rel_velocity_diff')} "
            f"(relative velocity, grain {check.get('worst_grain')}), beyond the tolerance "
            f"{scene.check_tolerance:g}")
        exc = CrossCheckError(f"{detail}; the run is in {target}, marked failed, and {out} "
                              "keeps the previous result")
        exc.result = RunResult(status, target, summary)
        raise exc
    return RunResult(status, out, summary)
