"""granchain: waves in a vertical granular chain under gravity, in LAMMPS,
checked against an in-house integrator (Phys. Rev. E 63, 061310).

The library in four calls::

    import granchain
    scene = granchain.Scene(grains=300, v_impulse=0.01)   # inputs only, checked field by field
    plan = granchain.plan(scene)                           # what a run does: pure, no I/O
    record = granchain.run(scene, out="runs/demo")         # the run, published whole
    record.status, record.exponents["velocity"]["exponent"], record.probes["velocity"]

and a parameter study, the command line's ``sweep`` from Python::

    table = granchain.sweep("sweeps/steel", material="steel", diameter="8 mm", gravity=0,
                            grains=30, v_impulse="0.1 m/s:1 m/s:10", engine="reference")
    table["v_impulse_m_s"], table["pulse_speed_m_s"]

``run`` never changes matplotlib's backend, the working directory or the
environment, and starts no process, so it is safe in a notebook or a thread;
LAMMPS runs in a worker thread of its own, stopped if the run is interrupted.
The command line (``granchain --help``) is a thin layer over it.
"""

import dataclasses
import sys

from .errors import EngineError, InputError, StabilityError
from .model.plan import Plan, plan
from .model.scene import Scene
from .record import RunRecord
from .version import __version__


def run(scene: Scene, out="granchain-run", progress=None,
        accept_precision: float | None = None, animate: bool = False) -> RunRecord:
    """Run ``scene`` end to end into the folder ``out`` and return its record
    (``status``, exponents, cross-check, timings, and the probe arrays in
    ``probes``). A failed run is a record too (its status says how it failed);
    bad input raises InputError before anything runs, and so does a LAMMPS
    run whose cross-check could not resolve its tolerance (LAMMPS's rounding
    on a long chain or under a weak impulse), unless ``accept_precision`` is at
    least the precision predicted: the run then reports its cross-check as
    ``unresolved``. ``progress``: a callable taking one line of text, or None.
    ``animate`` writes ``animation.gif`` too; ``Scene(trajectory=F)`` keeps F
    frames of the whole chain (``trajectory.npz``) for it and for viewers."""
    from .jobs import run as one_run
    return one_run.run(one_run.prepare(scene, accept_precision), out,
                       progress=progress or (lambda msg: None), animate=animate)


def scene_file(path, **overrides) -> Scene:
    """The Scene a TOML scene file describes (docs/scene-files.md), checked field
    by field, as ``granchain run --scene`` reads it; ``overrides``: fields by name
    as the command line's options take them (``engine="reference"``)."""
    from .inputs import load_file
    return load_file(path, overrides=overrides)


def modes(scene: Scene):
    """The linear modes of ``scene``'s chain at rest and its pass bands
    (``model.modes.Modes``: frequencies in Hz, shapes, which lie in a band and
    which an end localises; docs/modes.md). A chain without an impulse, a
    striker or a drive is valid here."""
    from .model import modes as _modes
    return _modes.of_scene(scene)


def load(folder) -> RunRecord:
    """The record of the run stored in ``folder``, its probe arrays in ``probes``."""
    return RunRecord.load(folder)


def frames(folder, source: str = "auto"):
    """The whole-chain frames of the run in ``folder`` (``views.frames.Frames``:
    ``time``, ``grain``, ``velocity``, ``displacement``, rest ``position``,
    ``units``): its trajectory where it kept one, else its snapshots."""
    from .views import frames as _frames
    return _frames.load(folder, source)


def space_time(folder, ax=None, source: str = "probes"):
    """The run's space-time map (velocity over depth and time, theory's front
    over it) on ``ax`` (a new matplotlib Figure's when None); returns the Axes.
    ``source``: ``probes`` (dense in time) or ``trajectory`` (every grain)."""
    from .views import spacetime
    return spacetime.from_folder(folder, ax, source)


def animate(folder, out, quantity: str = "velocity", fps: float = 10, size=(800, 450),
            source: str = "auto"):
    """The run's animation (``.gif``, or ``.mp4`` where ffmpeg is found) into
    ``out``: each frame the grains' ``quantity`` (velocity or displacement)
    over depth, with the time and the leading front; returns its path."""
    from .views import animation
    return animation.animate(folder, out, quantity, fps, size, source)


def export(folder, out, format: str, source: str = "auto"):
    """The run's frames as a file viewers open: ``format`` ``extxyz`` (OVITO,
    ASE, MDAnalysis), ``lammps-dump`` (OVITO, VMD) or ``netcdf`` (xarray);
    returns its path."""
    from .views import export as _export
    return _export.export(folder, out, format, source)


def spectrum(folder, out=None) -> dict:
    """The spectra of the run in ``folder``, as ``granchain spectrum`` writes
    them: each probe's amplitude spectrum, the transmission from the drive (or
    the top probe) to every probe, the band edges measured and the theory's
    bands, published with ``spectrum.png`` into ``out`` (default
    ``RUN.spectrum`` beside the run); returns ``spectrum.json``'s content,
    arrays as NumPy arrays (docs/spectra.md)."""
    from .views import spectrum as _spectrum
    return _spectrum.spectrum(folder, out)


def sweep(out, *, scene=None, set=(), materials=None, jobs: int | None = None,
          scheduler: str | None = None, tls_ca_file=None, tls_cert=None, tls_key=None,
          insecure: bool = False, cluster: str | None = None, cluster_jobs: int | None = None,
          cluster_cores: int | None = None, cluster_memory: str | None = None,
          cluster_walltime: str | None = None, cluster_queue: str | None = None,
          cluster_account: str | None = None, cluster_interface: str | None = None,
          plots: bool = False, deck_files: bool = False, animate: bool = False,
          quiet: bool = True, **axes):
    """Run a parameter study into the folder ``out``, as ``granchain sweep``
    does, and return its index as a table (``jobs.table.Table``: a column by
    name, ``table["pulse_speed_m_s"]``, and ``rows``, ``units``).

    ``axes``: any option of ``granchain run`` by its field's name, one value or
    an axis, as the command line takes it (``v_impulse="0.1 m/s:1 m/s:10"``,
    ``p=[1.2, 1.5]``, ``material="steel"``); ``scene``: a scene file, whose
    fields ``set`` reaches (``["grains[1].diameter=4 mm:8 mm:9"]``);
    ``materials``: a materials file (``jobs.study.Study``). Every scene is
    checked before any runs (InputError naming the option); a stored scene is
    reused. Where it runs, as the command line's options say it
    (docs/scaling.md): ``jobs`` slots of the local Dask cluster; a running
    ``scheduler`` (``tls://`` with ``tls_ca_file``, ``tls_cert``, ``tls_key``;
    a plain one off the loopback only with ``insecure``); or batch jobs,
    ``cluster="slurm"`` or ``"pbs"`` with ``cluster_jobs``, ``cluster_cores``,
    ``cluster_memory``, ``cluster_walltime``, ``cluster_queue``,
    ``cluster_account``, ``cluster_interface``. ``plots``, ``animate``: each
    scene's figures and ``animation.gif`` too."""
    from .jobs import cluster as clusters, sweep as sweeps, table
    from .jobs.study import AXES, Study
    known = {f.name for f in dataclasses.fields(Scene)} - {"chain", "units"} | {"material", "floor"}
    for name, value in axes.items():
        if name not in known:
            raise InputError(name, value, f"is no field of a scene; the fields are "
                                          f"{', '.join(sorted(known))}")
    spec = clusters.batch_spec(cluster, slots=jobs, scheduler=scheduler, jobs=cluster_jobs,
                               cores=cluster_cores, memory=cluster_memory,
                               walltime=cluster_walltime, queue=cluster_queue,
                               account=cluster_account, interface=cluster_interface)
    if scheduler is not None:
        scheduler = clusters.Scheduler.checked(scheduler, tls_ca_file, tls_cert, tls_key, insecure)
    else:
        clusters.scheduler_security(None, tls_ca_file, tls_cert, tls_key, insecure)
    fields = {k: (str(v) if k in AXES and not isinstance(v, (list, tuple)) else v)
              for k, v in axes.items()}
    study = Study.of(scene=scene, set=set, materials=materials, **fields)
    told = None if quiet else (lambda message: print(f"granchain: {message}", file=sys.stderr))
    sweeps.run(study.scenes(told), out, jobs=jobs, quiet=quiet, scheduler=scheduler, cluster=spec,
               plots=plots, deck_files=deck_files, animate=animate)
    return table.read(out)


def calibrate(scene, data, fit, out="results/calibration", *, time_offset: bool = True,
              start: dict | None = None, lammps: bool = True, progress=None) -> dict:
    """Fit fields of the scene file ``scene`` to the measured traces ``data``
    (a CSV: time in s, ``force_K`` in N or ``velocity_K`` in m/s), as
    ``granchain calibrate`` does: ``fit`` is a list of ``"PATH=LO:HI"``
    (``"young_modulus=100 GPa:300 GPa"``), ``start`` initial values by path
    (SI). Publishes ``calibration.json``, ``fit.png`` and the best model's run
    into ``out`` and returns calibration.json's content (docs/calibration.md)."""
    from .jobs import calibrate as calibration
    return calibration.calibrate(scene, data, list(fit), out, time_offset=time_offset,
                                 start=start, lammps=lammps, progress=progress or (lambda m: None))


__all__ = ["Scene", "Plan", "plan", "scene_file", "run", "sweep", "calibrate", "load", "frames", "space_time",
           "animate", "export", "modes", "spectrum", "RunRecord", "InputError", "EngineError",
           "StabilityError", "__version__"]
