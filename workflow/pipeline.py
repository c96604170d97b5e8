"""One scene end to end: deck, engine, dumps, cross-check, peaks, fits, plots.

``run_scene(scene, out)`` builds the run in a staging folder beside ``out``
and publishes it by rename, so a folder under its own name is always a whole
run. With the LAMMPS engine the reference integrator runs at the same time on
the other core (LAMMPS releases the GIL while it runs), and the run fails with
:class:`CrossCheckError` when the two disagree beyond the scene's tolerance;
that run is still published, marked ``failed``, for inspection.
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

from . import __version__, crosscheck, deck, engine, fits, observables, reference, store, theory
from .errors import CrossCheckError, EngineError
from .scene import Scene

FILES = {
    "scene": "scene.json", "probes": "probes.npz", "peaks": "peaks.csv", "fit": "fit.json",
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
    import numpy
    v = {"granchain": __version__, "python": platform.python_version(), "numpy": numpy.__version__}
    try:
        import MDAnalysis
        v["MDAnalysis"] = MDAnalysis.__version__
    except ImportError:
        pass
    if lammps_version:
        v["lammps"] = lammps_version
    return v


def _warm_up():
    """Import what post-processing needs, and draw once (fonts, renderer), while
    LAMMPS runs: this core is otherwise idle then."""
    import MDAnalysis.coordinates.LAMMPS  # noqa: F401
    from . import plots
    ax = plots._axes(None, figsize=(1, 1))
    ax.loglog([1, 2], [1, 2], "o", label="x")
    ax.set_xlabel("h")
    ax.legend()
    ax.figure.canvas.draw()
    import matplotlib.pyplot as plt
    plt.close(ax.figure)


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
            raise EngineError("the process reading the snapshot dump died") from None
        finally:
            proc.join()
        if kind == "error":
            raise value
        return value
    return result


def _snapshots_and_figure(folder: Path, scene: Scene, png: Path):
    """Read the snapshot dump, measure the lobe widths and draw Fig. 1 (runs in a
    child process, beside the probes' reading)."""
    from . import dumps, plots
    steps, velocity = dumps.read_snapshots(folder, scene, deck.SNAPSHOT_DUMP)
    plots.save(plots.snapshots(steps * scene.dt, velocity, scene), png)
    return (steps, velocity), observables.snapshot_widths(velocity, scene.v_impulse)


def _run_engines(scene: Scene, folder: Path, progress):
    """LAMMPS in a thread, the reference here; both at once."""
    outcome = {}

    def lammps_job():
        try:
            outcome["engine_s"], outcome["version"] = engine.run_lammps(folder, deck.INPUT, deck.LOG)
        except BaseException as exc:   # re-raised in the caller's thread
            outcome["error"] = exc

    thread = None
    if scene.engine == "lammps":
        thread = threading.Thread(target=lammps_job, name="lammps", daemon=True)
        thread.start()
    progress(f"{'LAMMPS and the reference' if thread else 'reference'}: "
             f"{scene.grains} grains, {scene.steps} steps of {scene.dt:.3g}")
    ref = reference.run(scene)
    _warm_up()
    if thread is not None:
        thread.join()
        if "error" in outcome:
            raise outcome["error"]
    return ref, outcome.get("engine_s", 0.0), outcome.get("version")


def _analyse(scene: Scene, tmp: Path, ref, progress):
    """The run's trajectory, peaks and cross-check; both figures drawn on the way.

    With LAMMPS, a child process reads the snapshot dump and draws Fig. 1
    while this one reads the probes and draws Fig. 2, which needs no snapshot.
    """
    from . import plots
    if scene.engine == "lammps":
        from . import dumps   # MDAnalysis is imported only when a dump is read
        progress("reading dumps")
        snapshot_job = _in_child(_snapshots_and_figure, tmp, scene, tmp / FILES["snapshots_png"])
        probes = dumps.read_probes(tmp, scene, deck.PROBE_DUMP)
        peaks = observables.measure_probes(probes[0] * scene.dt, scene.probe_grains, probes[1],
                                           probes[2], scene.v_impulse)
    else:
        traj = ref.trajectory
        plots.save(plots.snapshots(traj.snapshot_time, traj.snapshot_velocity, scene),
                   tmp / FILES["snapshots_png"])
        peaks = observables.measure_probes(traj.time, traj.grain, traj.velocity,
                                           traj.displacement, scene.v_impulse)
    progress("fits and plots")
    plots.save(plots.peaks(peaks, fits.fit_peaks(peaks, scene), scene), tmp / FILES["peaks_png"])
    if scene.engine == "lammps":
        snapshots, widths = snapshot_job()
        traj = dumps.trajectory(scene, probes, snapshots)
        check = crosscheck.compare(traj, ref.trajectory, scene.v_impulse,
                                   scene.crosscheck_tolerance)
    else:
        widths = observables.snapshot_widths(traj.snapshot_velocity, scene.v_impulse)
        check = {"status": "not run", "max_rel_velocity_diff": None,
                 "reason": "engine is the reference integrator"}
    return traj, observables.with_widths(peaks, *widths), check


def run_scene(scene: Scene, out, progress=lambda msg: None) -> RunResult:
    """Run ``scene`` into the folder ``out`` (replaced only by a complete run)."""
    t_start = time.perf_counter()
    out = store.check_writable(out)
    with store.staging(out) as tmp:
        for name, text in deck.build(scene).items():
            (tmp / name).write_text(text)
        ref, engine_s, lammps_version = _run_engines(scene, tmp, progress)
        traj, peaks, check = _analyse(scene, tmp, ref, progress)
        fitted = fits.fit_peaks(peaks, scene)
        th = theory.weak_exponents(scene.p)
        status = "failed" if check["status"] == "failed" else "ok"

        store.save_npz(tmp / FILES["probes"], traj.probes_npz())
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
                   "overhead_s": total - max(engine_s, ref.wall_s), "total_s": total}
        store.write_json(tmp / FILES["scene"], {
            "status": status, "inputs": scene.inputs(), "derived": scene.derived(),
            "versions": _versions(lammps_version), "git_commit": _git_commit(),
            "timings": timings,
            "reference": {"steps": ref.steps, "force_evaluations": ref.force_evaluations},
        })
        files = {k: str(out / v) for k, v in FILES.items() if (tmp / v).exists()}
        store.publish(tmp, out)
    summary = {
        "status": status,
        "scene": {**scene.inputs(), "derived": scene.derived()},
        "exponents": {q: (None if f is None else
                          {k: f[k] for k in ("exponent", "stderr", "systematic", "fit_range")})
                      for q, f in fitted.items()},
        "theory_weak": th,
        "crosscheck": {k: check.get(k) for k in ("status", "max_rel_velocity_diff", "tolerance")},
        "timings": timings,
        "files": files,
    }
    if status == "failed":
        raise CrossCheckError(
            f"LAMMPS and the reference differ by {check.get('max_rel_velocity_diff', 'n/a')} "
            f"(relative velocity, grain {check.get('worst_grain')}), beyond the tolerance "
            f"{scene.crosscheck_tolerance:g}; the run in {out} is marked failed")
    return RunResult(status, out, summary)
