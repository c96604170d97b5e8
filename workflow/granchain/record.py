"""The record of one run: a frozen value with an explicit status.

``status`` is one of ``STATUSES``:

- ``ok``: both engines ran, the cross-check passed (or the reference ran
  alone, or the run accepted a precision the cross-check cannot vouch for
  and its cross-check is ``unresolved``), everything was measured; published
  as the run folder;
- ``crosscheck_failed``: LAMMPS and the reference disagree beyond the
  tolerance; measured, but published as ``<out>.failed`` and not a result;
- ``unstable``: a run-time guard stopped an engine (``failure`` says which,
  where and why, and suggests a step); nothing measured, ``<out>.failed``;
- ``engine_error``: an engine failed otherwise (LAMMPS's own message);
  nothing measured, ``<out>.failed``.

A record writes itself into its run folder as ``record.json`` and loads from
there (``RunRecord.load``); sweeps, the paper's tables and the CLI read records,
not dictionaries. ``probes`` holds the probe arrays of ``probes.npz`` (loaded on
demand from a stored record); they are not part of ``record.json``. A run's
``scene.json`` is the record too, with its provenance (``write_scene``): the
record assembles it, and nothing else does.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import platform
from importlib import metadata
import resource
import subprocess
from pathlib import Path

import numpy as np

from . import store
from .model.dissipation import lammps_coeff_restitution
from .engines.lammps import imports as _imports, names as _names
from .model import drive, layout as _layout, sensors
from .version import __version__

#: a run's status (the module says what each means)
STATUSES = ("ok", "crosscheck_failed", "unstable", "engine_error")
#: a cross-check's own status: ``passed`` (within the tolerance, which the floor
#: resolves), ``failed``, ``unresolved`` (within tolerance plus floor, but the
#: floor exceeds the tolerance at the weakest reached probe, so the check
#: vouches only for its ``resolution``), ``not run`` (the reference alone)
CROSSCHECK_STATUSES = ("passed", "failed", "unresolved", "not run")
FILE = "record.json"
SCENE = "scene.json"
PROBES = "probes.npz"
# a run folder's files by role (``RunRecord.files``); what a run that measured holds
RUN_FILES = {
    "scene": SCENE, "probes": PROBES, "snapshots": "snapshots.npz", "peaks": "peaks.csv",
    "fit": "fit.json", "crosscheck": "crosscheck.json", "log": _names.LOG,
    "snapshots_png": "snapshots.png", "peaks_png": "peaks.png", "deck": _names.INPUT,
    "record": FILE, "manifest": store.MANIFEST,
    "energy": "energy.csv", "energy_png": "energy.png",     # a dissipative run's
    "trajectory": "trajectory.npz",                         # where the scene keeps one
    "spacetime_png": "spacetime.png", "animation": "animation.gif",
}
MEASURED = ("probes", "snapshots", "peaks", "fit", "crosscheck")
DISSIPATIVE_FILES = ("energy", "energy_png")     # written by a dissipative run only
ON_REQUEST_FILES = ("trajectory", "animation")    # written with --trajectory, --animate only
#: what to cite for a run (``record.json`` ``cite``, ``granchain --version``): the
#: software as CITATION.cff says, and the paper whose simulations it reproduces
CITE = {
    "software": "granchain", "license": "MIT", "citation_file": "CITATION.cff",
    "reproduces": {"authors": ["Jongbae Hong", "Aiguo Xu"],
                   "title": "Effects of gravity and nonlinearity on the waves in the granular chain",
                   "journal": "Phys. Rev. E", "volume": 63, "issue": 6, "article": "061310",
                   "year": 2001, "doi": "10.1103/PhysRevE.63.061310"},
}
PAPER = "Phys. Rev. E 63, 061310 (2001)"     # the paper, as ``granchain --version`` names it


@dataclasses.dataclass(frozen=True)
class RunRecord:
    """One run, whatever its outcome.

    inputs: the scene's inputs as given; derived: what the plan and the deck
    chose (as in ``scene.json``). exponents: per quantity ``{exponent, stderr,
    systematic, fit_range}`` or None. measures: the leading pulse's speed,
    deepest probe, peak velocity and force there (``analysis.pulse``), in the
    output's units. crosscheck: ``status`` (one
    of ``CROSSCHECK_STATUSES``), ``max_rel_velocity_diff``, ``tolerance``,
    ``resolution``, and for a run that accepted a precision
    ``accepted_precision`` and ``predicted_resolution``. timings:
    ``engine_s``, ``reference_s``, ``overhead_s``, ``total_s``,
    ``phases_s`` (``jobs.run.PHASES``), ``peak_memory_mb``. files: what the run folder holds, by role, each named relative
    to it. failure: for
    a failed run, ``kind`` and ``message`` (and for ``unstable`` the guard's
    ``engine``, ``cause``, ``step``, ``suggested_timestep``). extra: what only
    ``scene.json`` holds (``units``, ``versions``, ``git_commit``, and for a
    run that measured ``reference`` and ``energy``), in that order; it is not
    part of ``record.json`` and not read back by ``load``.
    """

    status: str
    out: Path | None
    inputs: dict
    derived: dict
    exponents: dict = dataclasses.field(default_factory=dict)
    theory_weak: dict = dataclasses.field(default_factory=dict)
    crosscheck: dict = dataclasses.field(default_factory=dict)
    measures: dict = dataclasses.field(default_factory=dict)
    timings: dict = dataclasses.field(default_factory=dict)
    files: dict = dataclasses.field(default_factory=dict)
    failure: dict | None = None
    probes: dict | None = dataclasses.field(default=None, compare=False, repr=False)
    extra: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {', '.join(STATUSES)}, not {self.status!r}")
        check = (self.crosscheck or {}).get("status")
        if check is not None and check not in CROSSCHECK_STATUSES:
            raise ValueError(f"crosscheck status must be one of {', '.join(CROSSCHECK_STATUSES)}, "
                             f"not {check!r}")
        if check == "unresolved" and self.status == "crosscheck_failed":
            raise ValueError("an unresolved cross-check is not a failed one")

    @property
    def resolved(self) -> bool:
        """The cross-check vouches for its tolerance (passed), or none was run."""
        return (self.crosscheck or {}).get("status") in ("passed", "not run", None)

    @property
    def ok(self) -> bool:
        """The status is ``ok``."""
        return self.status == "ok"

    @property
    def message(self) -> str | None:
        """What went wrong, on one line (None for a run that is ok)."""
        return None if self.failure is None else self.failure.get("message")

    def summary(self) -> dict:
        """The JSON object of ``granchain run --json``."""
        out = {"status": self.status, "scene": {**self.inputs, "derived": self.derived},
               "exponents": self.exponents, "theory_weak": self.theory_weak,
               **({"measures": self.measures} if self.measures else {}),
               "crosscheck": self.crosscheck, "timings": self.timings, "files": self.files}
        if self.failure is not None:
            out["failure"] = self.failure
        return out

    def to_json(self) -> dict:
        """``record.json``: ``summary``'s keys and last ``cite`` (``CITE`` with
        granchain's version); no path but the files' names, relative to the
        folder the record lies in (its folder is where it is loaded from)."""
        return {"status": self.status,
                **{k: v for k, v in self.summary().items() if k != "status"},
                "cite": {**CITE, "version": __version__}}

    def write(self, folder) -> None:
        """``folder/record.json``, atomically."""
        store.write_json(Path(folder) / FILE, self.to_json())

    def scene_document(self) -> dict:
        """``scene.json``: status (and, for a run that measured nothing, its
        failure; a failed cross-check is in ``crosscheck.json``), inputs, derived
        values, then ``extra`` with the timings after the provenance."""
        doc = {"status": self.status}
        if self.failure is not None and self.status in ("unstable", "engine_error"):
            doc["failure"] = self.failure   # a run that measured nothing says why here
        doc.update(inputs=self.inputs, derived=self.derived)
        for key in ("units", "versions", "git_commit"):
            if key in self.extra:
                doc[key] = self.extra[key]
        doc["timings"] = self.timings
        doc.update({k: v for k, v in self.extra.items()
                    if k not in ("units", "versions", "git_commit")})
        return doc

    def write_scene(self, folder) -> None:
        """``folder/scene.json``, atomically."""
        store.write_json(Path(folder) / SCENE, self.scene_document())

    @classmethod
    def load(cls, folder, probes: bool = True) -> "RunRecord":
        """The record stored in ``folder`` (raises OSError or ValueError if it is
        missing or is not a record), with its probe arrays unless ``probes=False``."""
        folder = Path(folder)
        doc = json.loads((folder / FILE).read_text())
        scene = dict(doc["scene"])
        derived = scene.pop("derived")
        arrays = None
        if probes and (folder / PROBES).exists():
            with np.load(folder / PROBES) as z:
                arrays = {k: z[k] for k in z.files}
        return cls(status=doc["status"], out=folder, inputs=scene, derived=derived,
                   exponents=doc.get("exponents") or {}, theory_weak=doc.get("theory_weak") or {},
                   measures=doc.get("measures") or {},
                   crosscheck=doc.get("crosscheck") or {}, timings=doc.get("timings") or {},
                   files=doc.get("files") or {}, failure=doc.get("failure"), probes=arrays)

    def with_out(self, out: Path) -> "RunRecord":
        return dataclasses.replace(self, out=out)


def derived(plan, lay) -> dict:
    """Every value the plan (``model.plan``) and its layout (``model.layout``)
    chose, as a run records it in ``scene.json``."""
    st, b, bu, sc = plan.statics, plan.bounds, plan.budget, plan.schedule
    deck_record = _layout.record(plan, lay)
    return {
        "static_overlap_top": float(st.overlaps[0]),
        "static_overlap_floor": float(st.overlaps[-1]),
        "dynamic_overlap_bound": b.dynamic_overlap,
        "table_overlap_range": [0.0, b.max_overlap],
        "table_length": deck_record["table_length"],
        "table_spacing_rsq": deck_record["table_spacing_rsq"],
        "omega_max": b.omega_max,
        "stability_limit": b.stability_limit,
        "timestep": bu.timestep,
        "timestep_chosen": bu.chosen,
        "steps": sc.steps,
        "run_time": sc.steps * bu.timestep,
        "measured_depth": sc.measured_depth,
        "echo_time_at_depth": sc.echo_time,
        "probe_grains": sc.probe_grains.tolist(),
        "fit_from": sc.fit_from,
        "sample_every": bu.sample_every,
        "sample_interval": bu.sample_every * bu.timestep,
        "snapshot_steps": sc.snapshot_steps.tolist(),
        "segment_ends": list(sc.segment_ends),
        "simulated_grains": st.grains,
        "deck_diameter": deck_record["deck_diameter"],
        "deck_types": deck_record["deck_types"],
        "deck_skin": deck_record["deck_skin"],
        "crosscheck_tolerance": bu.crosscheck_tolerance,
        "error_budget": bu.record(lay.table_length, b.signal_omega),
    }


# -- provenance -----------------------------------------------------------------

def is_shared(folder) -> bool:
    """Whether ``folder`` is a shared results folder (``store.shared``: it has a shared.json)."""
    return (Path(folder) / store.SHARED).is_file()


def restate(folder, shared: bool | None = None) -> bool:
    """A shared results folder that a job has written again, declared again as it
    now stands, by the same policy (``store.shared.share``: what it keeps with
    their hashes, what it leaves out), naming the granchain version and commit
    that wrote it; ``shared``: whether it was shared before the job replaced it
    whole (default: whether it is now). Returns whether it was restated."""
    folder = Path(folder)
    if not (is_shared(folder) if shared is None else shared):
        return False
    store.shared.share(folder, written_by())
    return True


def written_by() -> dict:
    """The granchain version and commit a shared folder's statement names."""
    return {"granchain": __version__, "git_commit": git_commit()}


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the code that runs (``-dirty`` with uncommitted changes), if in git;
    asked of git once per process (the code a process runs is the one it imported)."""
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
    """The versions a run ran with (``scene.json``): granchain, Python, NumPy,
    MDAnalysis (as installed: it is not imported for this) and LAMMPS's."""
    return {**_installed(), **({"lammps": lammps_version} if lammps_version else {})}


def lammps_version() -> str | None:
    """The installed LAMMPS's version as a run records it (``lammps.__version__``,
    the form of ``lammps.version()``, e.g. ``20250722``) and its Python package's
    (``2025.7.22.4.0``, with the update), without starting LAMMPS; None without LAMMPS."""
    try:
        module = _imports.quietly("lammps")
    except (ImportError, OSError):
        return None
    try:
        wheel = f" (Python package lammps {metadata.version('lammps')})"
    except metadata.PackageNotFoundError:
        wheel = ""
    return f"{module.__version__}{wheel}"


def about() -> str:
    """What ``granchain --version`` prints, one fact a line, as a methods section
    needs them: granchain's version and commit, the versions of LAMMPS, Python,
    NumPy and MDAnalysis, and what to cite."""
    v = _installed()
    return "\n".join([f"granchain {v['granchain']}",
                      f"commit {git_commit() or 'unknown (not a git checkout)'}",
                      f"LAMMPS {lammps_version() or 'not installed'}",
                      f"Python {v['python']}",
                      f"NumPy {v['numpy']}",
                      f"MDAnalysis {v.get('MDAnalysis', 'not installed')}",
                      f"cite: see {CITE['citation_file']} (granchain) and {PAPER}"])


@functools.lru_cache(maxsize=1)
def _installed() -> dict:
    """The versions ``versions`` reads of the installation, once per process."""
    v = {"granchain": __version__, "python": platform.python_version(), "numpy": np.__version__}
    try:
        v["MDAnalysis"] = metadata.version("MDAnalysis")
    except metadata.PackageNotFoundError:
        pass
    return v


def peak_memory_mb() -> float:
    """Largest resident set of this process so far (LAMMPS runs inside it), in MiB.

    Linux's ``VmHWM`` where there is one: ``getrusage``'s ``ru_maxrss`` keeps, across
    ``exec``, the resident set of the process that forked this one, so a run started
    from a large process (a test runner, a notebook) would report its parent's size."""
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def damping_record(plan) -> dict:
    """A dissipative run's law and its parameters (``model.dissipation``), in the
    run's units, and what LAMMPS was given."""
    dm = plan.damping
    out = {"law": dm.law, "force": "max(eta delta^p + c0 delta^q d(delta)/dt, 0)",
           "q": dm.exponent, "lammps_pair": plan.pair}
    if dm.law == "viscoelastic":
        u = plan.statics.units
        scale = 1.0 if u.system == "program" else u.time      # the output's time unit
        out["dissipation_time"] = {"min": float(dm.times.min()) * scale,
                                   "max": float(dm.times.max()) * scale,
                                   "unit": "s" if u.system == "si" else "program time"}
    else:
        out.update(restitution=dm.restitution, gamma=dm.gamma,
                   lammps_coeff_restitution=lammps_coeff_restitution(dm.gamma))
    return out


def unit_names(plan) -> dict:
    """The name of the outputs' unit of time, velocity, length and force: SI for
    a physical scene, the run's program units otherwise."""
    si = plan.statics.units.system == "si"
    return {"time": "s" if si else "program time", "velocity": "m/s" if si else "program velocity",
            "length": "m" if si else "program length", "force": "N" if si else "program force"}


def units_record(plan) -> dict:
    """The unit of every output (``scene.json`` ``units``): SI for a physical
    scene, the run's program units otherwise, with their scales."""
    u = plan.statics.units
    unit = unit_names(plan)
    return {**u.record(),
            "derived": "the run's own units above (scene.json derived: steps, time step, overlaps)",
            "columns": {
        "probes.npz": {"time": unit["time"], "grain": "grain number (0 is a striker)",
                       "velocity": unit["velocity"], "displacement": unit["length"],
                       **({name: unit["force"] for name in sensors.NAMES}
                          if plan.scene.forces else {}),
                       **_drive_columns(plan, unit)},
        "snapshots.npz": {"time": unit["time"], "velocity": unit["velocity"],
                          "displacement": unit["length"]},
        **({"trajectory.npz": {"time": unit["time"], "grain": "grain number (0 is a striker)",
                               "velocity": unit["velocity"], "displacement": unit["length"]}}
           if len(plan.schedule.frame_steps) else {}),
        "peaks.csv": {"grain": "grain number", "depth": "grains", "v_peak": unit["velocity"],
                      "t_peak": unit["time"], "a_peak": unit["length"], "t_arrival": unit["time"],
                      "rise_time": unit["time"], "speed": f"grains per {unit['time']}",
                      "width": "grains", "v_peak2": unit["velocity"], "a_peak2": unit["length"]},
        "fit.json": {"exponent": "of depth in grains", "prefactor": "the quantity's unit"},
        "crosscheck.json": {"max_abs_v": unit["velocity"], "max_abs_dv": unit["velocity"],
                            "noise_floor": unit["velocity"],
                            "max_abs_velocity_lammps": unit["velocity"],
                            "max_abs_snapshot_velocity_diff": unit["velocity"],
                            "others": "relative"}}}


def _drive_columns(plan, unit: dict) -> dict:
    """The units of a driven run's drive series in ``probes.npz`` (``model.drive.series``)."""
    if plan.drive is None:
        return {}
    names = ("drive_force",) if plan.drive.force else ("drive_displacement", "drive_velocity")
    return {name: unit[drive.SERIES[name]] for name in names}
