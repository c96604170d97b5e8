"""The command line's options, and what they become in the library.

The library names fields and parameters (``v_impulse``, ``out``); ``flag``
maps them to options (``--v-impulse``, ``--out``) here and nowhere else. The
parent parsers hold the options several commands share; ``scene_from_args``,
``prepared`` and ``sweep_from_args`` turn options into checked scenes.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys

from ..errors import EngineError, InputError
from ..model.scene import ENGINES, PAIRS, TABLE_SPACINGS, TABLE_STYLES, Scene

DEFAULT_OUT = "granchain-run"
SCENE_FIELDS = {f.name for f in dataclasses.fields(Scene)}
RUN_PARAMETERS = {"accept_precision"}   # run_scene's own parameters, advised as field=value


def flag(name: str) -> str:
    """The command-line option of a library field or parameter (a scene file's
    or a materials file's field, ``file: grains[2].diameter``, stays as it is)."""
    if not re.fullmatch(r"[a-z][a-z_]*", name):
        return name
    return "--" + name.replace("_", "-")


def flags_in(text: str) -> str:
    """A library message with its ``field=value`` advice written as options
    (``timestep=0.001`` becomes ``--timestep 0.001``)."""
    return re.sub(r"\b([a-z][a-z_]*)=", lambda m: (flag(m.group(1)) + " ")
                  if m.group(1) in SCENE_FIELDS | RUN_PARAMETERS else m.group(0), text)


def refusal(exc: InputError) -> str:
    return f"granchain: {flag(exc.option)}: got {exc.value!r}; {flags_in(exc.allowed)}"


class Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # a value such as -1e3, -inf or -nan is a value, not an unknown option
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message):   # one line, no usage dump
        self.exit(2, f"granchain: {message}\n")


def number_option(text: str):
    """A number as typed: int when it is one, else float (NaN and inf included,
    so that the scene can refuse them by name)."""
    from ..inputs import number
    try:
        value = number("", text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(f"{exc.allowed}, got {text!r}") from None
    if isinstance(value, str):
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}")
    return value


def grains_option(text: str):
    return "auto" if text == "auto" else number_option(text)


OPTIONS = {   # scene field -> help
    "p": "contact exponent p in F = eta*delta^p (default 1.5)",
    "v_impulse": "impulse velocity of the top grain, downward (default 1e-3; 0 is the quiet chain)",
    "grains": "number of grains N, the chain's length (default 3000; 'auto' with --depth: "
              "just long enough to keep the floor's echo out)",
    "gravity": "gravitational acceleration g (default 1; 0 is the horizontal chain)",
    "eta": "contact constant eta (default 5657)",
    "mass": "grain mass m (default 1)",
    "diameter": "grain diameter D0 (default 100)",
    "timestep": "time step (default: chosen from the stiffest contact)",
    "duration": "simulated time (default: until the leading signal passes the deepest measured grain)",
    "depth": "deepest measured grain (default: deepest before the floor's echo)",
    "probes": "number of probe grains log-spaced over the fit range (default 24)",
    "snapshots": "number of whole-chain snapshots (default 32)",
    "table_points": "length of the LAMMPS contact table (default: chosen from the overlaps)",
    "tolerance": "error budget: relative error allowed on peak velocity; the step, table and "
                 "sampling are chosen to meet it (default 1e-4)",
    "samples_per_period": "probe samples per period of the top contact (default: from the budget)",
    "crosscheck_tolerance": "largest allowed max|dv|/max|v| between LAMMPS and the reference "
                            "(default: the budget's engine share, 0.35 x tolerance)",
    "precompression": "constant downward force on grain 1, part of the static state (default 0)",
    "dissipation_time": "viscoelastic contacts: the dissipation time A of every contact, "
                        "F = eta (delta^p + A d(delta^p)/dt) (default: the materials', else none)",
    "restitution": "constant-restitution contacts: every contact, the floor's included, "
                   "dissipates so that a binary collision has restitution e, 0 < e <= 1",
}
UNITS_HELP = (" A dimensional value is in program units, or carries a unit ('8 mm', '0.5 m/s'); "
              "once one does, every one must.")
CHOICES = {   # scene field -> (choices, help)
    "engine": (ENGINES, "lammps (cross-checked against the reference) or reference alone"),
    "table_style": (TABLE_STYLES, "LAMMPS table interpolation (default spline)"),
    "table_spacing": (TABLE_SPACINGS, "knots of the written table, even in r**2 or in r (default rsq)"),
    "pair": (PAIRS, "table (default); lepton, the analytic law without a table (slower); or "
                    "granular, LAMMPS's own Hertz contact of beads of a material (pair_style "
                    "granular hertz/material, units si)"),
}


# -- parent parsers: options several commands share ---------------------------

def scene_parent(axes: bool) -> argparse.ArgumentParser:
    from ..inputs import DIMENSIONAL
    parent = Parser(add_help=False)
    for field, text in OPTIONS.items():
        if axes:
            kind = str
        else:
            kind = grains_option if field == "grains" else (str if field in DIMENSIONAL else number_option)
        parent.add_argument(flag(field), dest=field, type=kind, default=None,
                            help=text + ("; an axis: a,b,c, lo:hi:n (log-spaced) or lo:hi:n:lin, "
                                         "with units where the scene is physical" if axes else ""))
    parent.add_argument("--material", default=None,
                        help="beads of this material (steel, stainless steel, brass, aluminium, "
                             "tungsten carbide, soda-lime glass, ptfe, nylon, or one of "
                             "--materials); with --diameter and --grains, in SI")
    parent.add_argument("--floor", default=None,
                        help="the floor under the last bead: a material, or rigid (default)")
    parent.add_argument("--materials", default=None,
                        help="a materials.toml that adds or overrides materials")
    parent.add_argument("--scene", default=None,
                        help="a scene file (TOML): the chain from the top, segment by segment "
                             "(docs/scene-files.md); other options override its fields")
    for field, (choices, text) in CHOICES.items():
        parent.add_argument(flag(field), dest=field, choices=choices, default=None, help=text)
    parent.add_argument("--literal-deck", action="store_true",
                        help="write the deck with the real diameter (coordinates up to N*D0, "
                             "more rounding) instead of the compact, equivalent geometry")
    parent.add_argument("--no-window", action="store_true",
                        help="integrate the whole chain at every step, in both engines, instead "
                             "of only the grains the signal can have reached")
    parent.add_argument("--trajectory", dest="trajectory", type=number_option, nargs="?",
                        const=DEFAULT_FRAMES, default=None, metavar="FRAMES",
                        help=f"keep the whole chain at FRAMES times evenly spaced over the run "
                             f"(default {DEFAULT_FRAMES}) as trajectory.npz, float64, for "
                             "animations and viewers (granchain animate, export)")
    drive = parent.add_argument_group("a drive (instead of an impulse or a striker; "
                                      "docs/driven.md)")
    drive.add_argument("--drive", dest="drive_kind", choices=DRIVE_KINDS, default=None,
                       help="an actuator's face on grain 1, moved by a sine, a chirp, noise or a "
                            "recorded signal; the precompression acts through it")
    for name, text in DRIVE_OPTIONS.items():
        drive.add_argument(f"--drive-{name}", dest=f"drive_{name}", default=None, help=text)
    parent.add_argument("--no-forces", action="store_true",
                        help="dump the probes alone, without the neighbours whose displacements "
                             "give the force each probe reads (probes.npz then has no force)")
    return parent


DEFAULT_FRAMES = 200     # --trajectory's frames when none are given
DRIVE_KINDS = ("sine", "chirp", "noise", "signal")
DRIVE_OPTIONS = {   # --drive-NAME -> help; the [drive] table's field of that name
    "amplitude": "sine, chirp: the face's displacement into the chain ('1 nm')",
    "frequency": "sine: its frequency ('10 kHz')",
    "ramp": "cycles of a sin^2 envelope at the start (default 0)",
    "cycles": "sine: the face holds still after this many cycles",
    "from": "chirp: the frequency it sweeps from ('1 kHz')",
    "to": "chirp: the frequency it sweeps to ('40 kHz')",
    "sweep": "chirp: how long the sweep lasts (default: the run)",
    "band": "noise: its band, LO:HI ('1 kHz:40 kHz')",
    "rms": "noise: its rms displacement ('1 nm')",
    "seed": "noise: its random seed (default 0)",
    "file": "signal: a CSV of time (s) and displacement (m) or force (N)",
    "face": "the face: rigid (default) or a material",
}


def quiet_parent() -> argparse.ArgumentParser:
    parent = Parser(add_help=False)
    parent.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return parent


def jobs_parent() -> argparse.ArgumentParser:
    """Where a sweep's scenes run (``jobs.cluster``)."""
    parent = Parser(add_help=False)
    parent.add_argument("--jobs", type=number_option, default=None,
                        help="scene slots of the local Dask cluster (default: one per core this "
                             "process may use)")
    parent.add_argument("--scheduler", default=None,
                        help="run on the workers of a running Dask scheduler, e.g. "
                             "tls://head-node:8786 with --tls-ca-file, --tls-cert and --tls-key "
                             "(the --out folder must be on a file system they share; "
                             "docs/scaling.md)")
    parent.add_argument("--tls-ca-file", dest="tls_ca_file", default=None, metavar="FILE",
                        help="with a tls:// --scheduler: the authority its certificates are "
                             "signed by (PEM; default: Dask's distributed.comm.tls.ca-file)")
    parent.add_argument("--tls-cert", dest="tls_cert", default=None, metavar="FILE",
                        help="with a tls:// --scheduler: this client's certificate (PEM; "
                             "default: Dask's distributed.comm.tls.client.cert)")
    parent.add_argument("--tls-key", dest="tls_key", default=None, metavar="FILE",
                        help="the key of --tls-cert, unless its file holds it")
    parent.add_argument("--insecure", action="store_true",
                        help="use a plain tcp:// --scheduler off the loopback all the same: "
                             "whoever reaches it runs code as its workers' owner")
    parent.add_argument("--cluster", choices=("slurm", "pbs"), default=None,
                        help="start batch jobs of Dask workers (needs pip install "
                             "'granchain[cluster]'; docs/scaling.md)")
    parent.add_argument("--cluster-jobs", dest="cluster_jobs", type=number_option, default=None,
                        help="batch jobs to start (default 1)")
    parent.add_argument("--cluster-cores", dest="cluster_cores", type=number_option, default=None,
                        help="cores of each job, one scene slot each (default 8)")
    parent.add_argument("--cluster-memory", dest="cluster_memory", default=None,
                        help="memory of each job (default 16GB)")
    parent.add_argument("--cluster-walltime", dest="cluster_walltime", default=None,
                        help="wall time of each job (default 02:00:00)")
    parent.add_argument("--cluster-queue", dest="cluster_queue", default=None,
                        help="the queue or partition")
    parent.add_argument("--cluster-account", dest="cluster_account", default=None,
                        help="the account to charge")
    parent.add_argument("--cluster-interface", dest="cluster_interface", default=None,
                        help="the network interface the scheduler and the workers bind to, e.g. "
                             "ib0, eth0, or lo on one machine (default: the node's own address; "
                             "docs/scaling.md)")
    parent.add_argument("--dry-run", dest="dry_run", action="store_true",
                        help="with --cluster: print the job script it would submit, and stop")
    return parent


def cluster_spec(args) -> dict | None:
    """The batch-job cluster the options ask for (``jobs.cluster.batch_spec``,
    checked), or None."""
    from ..jobs import cluster
    if args.cluster is None and args.dry_run:
        raise InputError("dry_run", True, "shows a batch job's script: give --cluster too")
    return cluster.batch_spec(args.cluster, slots=args.jobs, scheduler=args.scheduler,
                              **{k: getattr(args, f"cluster_{k}") for k in cluster.BATCH_OPTIONS})


def where(args) -> None:
    """Check where a sweep-backed job's scenes run (``--jobs``, ``--scheduler``
    and how it is reached, ``--cluster``); the batch cluster's spec goes to
    ``args.cluster_spec``."""
    whole("jobs", args.jobs)
    if args.scheduler is not None and args.jobs is not None:
        raise InputError("jobs", args.jobs, "sizes the local cluster; a scheduler has its own "
                                            "workers")
    args.cluster_spec = cluster_spec(args)
    scheduler_security(args)


def scheduler_security(args) -> None:
    """Check how a running ``--scheduler`` is reached (``jobs.cluster.scheduler_security``):
    a plain one off the loopback refused without ``--insecure``, a TLS one with
    its files; ``args.scheduler`` becomes the checked ``jobs.cluster.Scheduler``,
    whose configuration the sweep's client alone is made with."""
    from ..jobs import cluster
    if args.scheduler is None:
        cluster.scheduler_security(None, args.tls_ca_file, args.tls_cert, args.tls_key,
                                   args.insecure)
        return
    args.scheduler = cluster.Scheduler.checked(args.scheduler, args.tls_ca_file, args.tls_cert,
                                               args.tls_key, args.insecure)


def dry_run(spec: dict) -> int:
    from ..jobs import cluster
    settings = {k: v for k, v in spec.items() if k not in ("kind", "jobs")}
    print(cluster.job_script(spec["kind"], **settings), end="")
    return 0


def progress_printer(args):
    if getattr(args, "quiet", False):
        return lambda msg: None
    return lambda msg: print(f"granchain: {msg}", file=sys.stderr)


# -- from options to library values -------------------------------------------

def scene_from_args(args, values: dict | None = None, edit=None) -> Scene:
    """The scene the options (or a scene file and the options) describe, checked
    field by field; units and materials as ``inputs`` reads them. ``values``:
    fields given instead of the options' (one point of a sweep's axes);
    ``edit``: what ``inputs.load_file`` does to the scene file first."""
    from .. import inputs
    given = {k: v for k, v in vars(args).items() if k in SCENE_FIELDS and v is not None
             and k not in (values or {})}
    if args.literal_deck:
        given["compact_deck"] = False
    if getattr(args, "no_window", False):
        given["window"] = False
    if getattr(args, "no_forces", False):
        given["forces"] = False
    given.update(values or {})
    for extra in ("material", "floor"):
        if getattr(args, extra, None) is not None:
            given[extra] = getattr(args, extra)
    return inputs.describe(_fixed(args, given), getattr(args, "scene", None),
                           getattr(args, "materials", None), edit)


def _fixed(args, given: dict) -> dict:
    """``given`` with what the options say beside the fields: the drive (``--drive``)."""
    if getattr(args, "drive_kind", None) is not None:
        return {**given, "drive": drive_from_args(args, given, getattr(args, "materials", None))}
    if any(getattr(args, f"drive_{n}", None) is not None for n in DRIVE_OPTIONS):
        name = next(n for n in DRIVE_OPTIONS if getattr(args, f"drive_{n}", None) is not None)
        raise InputError(f"drive_{name}", getattr(args, f"drive_{name}"), "give --drive KIND too")
    return given


def drive_from_args(args, given: dict, materials=None):
    """The Drive the ``--drive`` options describe (``inputs.drives``)."""
    from ..inputs import materials as user_materials
    from ..inputs.drives import parse_table
    from ..inputs.fields import is_physical, number
    spec = {"kind": args.drive_kind}
    for name in DRIVE_OPTIONS:
        value = getattr(args, f"drive_{name}", None)
        if value is None:
            continue
        key = {"sweep": "duration"}.get(name, name)
        if name == "band":
            lo, sep, hi = str(value).partition(":")
            if not sep:
                raise InputError("drive_band", value, "expected LO:HI, e.g. '1 kHz:40 kHz'")
            spec[key] = [number("drive_band", lo.strip()), number("drive_band", hi.strip())]
        elif name == "face":
            if str(value).strip().lower() == "rigid":
                spec["rigid"] = True
            else:
                spec["material"] = value
        elif name == "file":
            spec[key] = value
        else:
            spec[key] = number(f"drive_{name}", value)
    values = [v for k, v in spec.items() if k not in ("kind", "file", "material")]
    physical = (getattr(args, "scene", None) is not None or is_physical(given)
                or any(isinstance(v, str) for v in values + [x for v in values
                                                              if isinstance(v, list) for x in v]))
    table = user_materials.load(materials) if materials else None
    try:
        return parse_table(spec, "", physical, table=table)
    except InputError as exc:   # the options' names, not the table's
        option = exc.option.replace("drive.duration", "drive.sweep").replace("drive.", "drive_")
        option = {"drive_kind": "drive", "drive_material": "drive_face",
                  "drive_rigid": "drive_face"}.get(option, option)
        raise InputError(option, exc.value, exc.allowed) from None


def prepared(scene: Scene, accept_precision: float | None = None):
    """The scene checked and planned (``jobs.run.prepare``): every check that
    needs more than one input, before anything runs, LAMMPS's predicted
    precision included."""
    from ..jobs.run import prepare
    return prepare(scene, accept_precision)


def study_from_args(args):
    """The sweep's study (``jobs.study.Study``): the options' fields, each number
    field one value or an axis, the scene file and its ``--set`` paths."""
    from ..jobs.study import Study
    given = {k: v for k, v in vars(args).items() if k in SCENE_FIELDS and v is not None}
    if args.literal_deck:
        given["compact_deck"] = False
    if getattr(args, "no_window", False):
        given["window"] = False
    if getattr(args, "no_forces", False):
        given["forces"] = False
    for extra in ("material", "floor"):
        if getattr(args, extra, None) is not None:
            given[extra] = getattr(args, extra)
    fields = _fixed(args, {k: v for k, v in given.items() if k not in OPTIONS})
    return Study.of(scene=getattr(args, "scene", None), set=getattr(args, "set", None) or (),
                    materials=getattr(args, "materials", None),
                    **{k: v for k, v in given.items() if k in OPTIONS}, **fields)


def sweep_from_args(args) -> list:
    """The sweep's scenes (``study_from_args``: every combination of its axes,
    the options' and ``--set``'s, built as ``run`` builds one scene), every one
    checked and planned before any runs; a long wait for them is said first."""
    return study_from_args(args).scenes(progress_printer(args))


def whole(name: str, value, lo: int = 1, hi: int | None = None) -> None:
    if value is None:
        return
    if not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        allowed = f"expected a whole number >= {lo}" if hi is None else \
            f"expected a whole number from {lo} to {hi}"
        raise InputError(name, value, allowed)


def out_folder(args, *, replace: bool = False, index: str | None = None):
    from .. import store
    return store.check_writable(args.out, replace=replace, index=index, create=False)


def published(job, out):
    """Run a job that publishes ``out`` whole at its end: (its result, None), or
    (None, exit status) after one line on stderr when an engine fails (1) or
    the user interrupts it (130)."""
    try:
        return job(), None
    except EngineError as exc:
        print(f"granchain: {flags_in(str(exc))}", file=sys.stderr)
        return None, 1
    except KeyboardInterrupt:
        print(f"granchain: interrupted; {out} is untouched", file=sys.stderr)
        return None, 130
