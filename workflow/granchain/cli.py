"""The ``granchain`` command: a command table over the library.

Each subcommand is a row of ``COMMANDS``: its options (shared ones come from
parent parsers) and a handler that calls the library. The library names
fields and parameters (``v_impulse``, ``out``); ``flag`` maps them to options
(``--v-impulse``, ``--out``) here and nowhere else. Errors go to stderr as one
line, ``granchain: <option>: <what is wrong>``; bad input exits with status 2
before anything runs or is written, a failed run (LAMMPS error, instability,
cross-check beyond tolerance) or a folder that cannot be written (a full disk,
a read-only file system: the path and the cause) with status 1, an
interrupted one with 130.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
import sys
from pathlib import Path

from . import __version__
from .errors import EngineError, InputError
from .model.scene import ENGINES, INTEGER_FIELDS, PAIRS, TABLE_SPACINGS, TABLE_STYLES, Scene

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


def _refusal(exc: InputError) -> str:
    return f"granchain: {flag(exc.option)}: got {exc.value!r}; {flags_in(exc.allowed)}"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # a value such as -1e3, -inf or -nan is a value, not an unknown option
        self._negative_number_matcher = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)

    def error(self, message):   # one line, no usage dump
        self.exit(2, f"granchain: {message}\n")


def _number(text: str):
    """A number as typed: int when it is one, else float (NaN and inf included,
    so that the scene can refuse them by name)."""
    from .model.inputs import number
    try:
        value = number("", text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(f"{exc.allowed}, got {text!r}") from None
    if isinstance(value, str):
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}")
    return value


def _grains(text: str):
    return "auto" if text == "auto" else _number(text)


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

def _scene_parent(axes: bool) -> argparse.ArgumentParser:
    from .model.inputs import DIMENSIONAL
    parent = _Parser(add_help=False)
    for field, text in OPTIONS.items():
        if axes:
            kind = str
        else:
            kind = _grains if field == "grains" else (str if field in DIMENSIONAL else _number)
        parent.add_argument(flag(field), dest=field, type=kind, default=None,
                            help=text + (" ; a,b,c or lo:hi:n" if axes else ""))
    if not axes:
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
    parent.add_argument("--no-forces", action="store_true",
                        help="dump the probes alone, without the neighbours whose displacements "
                             "give the force each probe reads (probes.npz then has no force)")
    return parent


def _quiet_parent() -> argparse.ArgumentParser:
    parent = _Parser(add_help=False)
    parent.add_argument("--quiet", action="store_true", help="no progress on stderr")
    return parent


def _jobs_parent() -> argparse.ArgumentParser:
    """Where a sweep's scenes run (``jobs.cluster``)."""
    parent = _Parser(add_help=False)
    parent.add_argument("--jobs", type=_number, default=None,
                        help="scene slots of the local Dask cluster (default: one per core this "
                             "process may use)")
    parent.add_argument("--scheduler", default=None,
                        help="run on the workers of a running Dask scheduler, e.g. "
                             "tcp://head-node:8786 (the --out folder must be on a file system "
                             "they share)")
    parent.add_argument("--cluster", choices=("slurm", "pbs"), default=None,
                        help="start batch jobs of Dask workers (needs pip install "
                             "'granchain[cluster]'; docs/scaling.md)")
    parent.add_argument("--cluster-jobs", dest="cluster_jobs", type=_number, default=None,
                        help="batch jobs to start (default 1)")
    parent.add_argument("--cluster-cores", dest="cluster_cores", type=_number, default=None,
                        help="cores of each job, one scene slot each (default 8)")
    parent.add_argument("--cluster-memory", dest="cluster_memory", default=None,
                        help="memory of each job (default 16GB)")
    parent.add_argument("--cluster-walltime", dest="cluster_walltime", default=None,
                        help="wall time of each job (default 02:00:00)")
    parent.add_argument("--cluster-queue", dest="cluster_queue", default=None,
                        help="the queue or partition")
    parent.add_argument("--cluster-account", dest="cluster_account", default=None,
                        help="the account to charge")
    parent.add_argument("--dry-run", dest="dry_run", action="store_true",
                        help="with --cluster: print the job script it would submit, and stop")
    return parent


def _cluster(args) -> dict | None:
    """The batch-job cluster the options ask for (checked), or None."""
    from .jobs import cluster
    given = [k for k in ("cluster_jobs", "cluster_cores", "cluster_memory", "cluster_walltime",
                         "cluster_queue", "cluster_account") if getattr(args, k) is not None]
    if args.cluster is None:
        if given:
            raise InputError(given[0], getattr(args, given[0]), "needs --cluster slurm or pbs")
        if args.dry_run:
            raise InputError("dry_run", True, "shows a batch job's script: give --cluster too")
        return None
    if args.scheduler is not None:
        raise InputError("scheduler", args.scheduler, "give --scheduler or --cluster, not both")
    if args.jobs is not None:
        raise InputError("jobs", args.jobs, "sizes the local cluster; with --cluster use "
                                            "--cluster-jobs and --cluster-cores")
    _whole("cluster_jobs", args.cluster_jobs)
    _whole("cluster_cores", args.cluster_cores)
    cluster.jobqueue()                       # refused here, with how to install it
    spec = {**cluster.CLUSTER_DEFAULTS, "kind": args.cluster}
    for key in ("jobs", "cores", "memory", "walltime", "queue", "account"):
        value = getattr(args, f"cluster_{key}")
        if value is not None:
            spec[key] = value
    return spec


def _where(args) -> None:
    """Check where a sweep-backed job's scenes run (``--jobs``, ``--scheduler``,
    ``--cluster``); the batch cluster's spec goes to ``args.cluster_spec``."""
    _whole("jobs", args.jobs)
    if args.scheduler is not None and args.jobs is not None:
        raise InputError("jobs", args.jobs, "sizes the local cluster; a scheduler has its own "
                                            "workers")
    args.cluster_spec = _cluster(args)


def _dry_run(spec: dict) -> int:
    from .jobs import cluster
    settings = {k: v for k, v in spec.items() if k not in ("kind", "jobs")}
    print(cluster.job_script(spec["kind"], **settings), end="")
    return 0


def _progress(args):
    if getattr(args, "quiet", False):
        return lambda msg: None
    return lambda msg: print(f"granchain: {msg}", file=sys.stderr)


# -- from options to library values -------------------------------------------

def scene_from_args(args, axes: dict | None = None) -> Scene:
    """The scene the options (or a scene file and the options) describe, checked
    field by field; units and materials as ``model.inputs`` reads them."""
    from .model import inputs
    given = {k: v for k, v in vars(args).items() if k in SCENE_FIELDS and v is not None}
    if args.literal_deck:
        given["compact_deck"] = False
    if getattr(args, "no_window", False):
        given["window"] = False
    if getattr(args, "no_forces", False):
        given["forces"] = False
    given.update({k: v[0] for k, v in (axes or {}).items()})
    for extra in ("material", "floor"):
        if getattr(args, extra, None) is not None:
            given[extra] = getattr(args, extra)
    materials = getattr(args, "materials", None)
    if getattr(args, "scene", None) is not None:
        return inputs.load_file(args.scene, overrides=given, materials_file=materials)
    return inputs.scene(given, materials_file=materials)


def prepared(scene: Scene, accept_precision: float | None = None):
    """The scene's plan and deck layout: every check that needs more than one
    input, before anything runs, LAMMPS's predicted precision included
    (``jobs.run.check_precision``)."""
    from .engines import deck
    from .jobs.run import check_precision
    from .model.plan import plan
    pl = plan(scene)
    lay = deck.layout(pl)
    check_precision(pl, lay, accept_precision)
    return pl, lay


def sweep_from_args(args) -> list[Scene]:
    """The sweep's scenes; every value of every axis is checked before any runs."""
    from .jobs import sweep
    axes = {}
    for field in OPTIONS:
        text = getattr(args, field)
        if text is not None:
            axes[field] = sweep.parse_axis(field, text, field in INTEGER_FIELDS)
    base = scene_from_args(argparse.Namespace(**{**vars(args), **{f: None for f in axes}}), axes)
    varying = {k: v for k, v in axes.items() if len(v) > 1}
    scenes = sweep.expand(base, varying)
    for s in scenes:
        prepared(s)
    return scenes


def _whole(name: str, value, lo: int = 1, hi: int | None = None) -> None:
    if value is None:
        return
    if not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        allowed = f"expected a whole number >= {lo}" if hi is None else \
            f"expected a whole number from {lo} to {hi}"
        raise InputError(name, value, allowed)


def _out(args, *, replace: bool = False, index: str | None = None):
    from . import store
    return store.check_writable(args.out, replace=replace, index=index, create=False)


# -- the commands ---------------------------------------------------------------

def _report(rec) -> str:
    summary = rec.summary()
    lines = [f"status: {rec.status}   out: {rec.out}"]
    cc = summary["crosscheck"]
    if cc.get("max_rel_velocity_diff") is not None:
        lines.append(f"cross-check: max |dv|/max|v| = {cc['max_rel_velocity_diff']:.2e} "
                     f"(tolerance {cc['tolerance']:g}, {cc['status']}"
                     + (f": resolves {cc['resolution']:.2g}" if cc["status"] == "unresolved" else "")
                     + ")")
    lines.append(f"{'quantity':<13}{'exponent':>10}{'stderr':>9}{'system.':>9}{'theory':>9}   fit range")
    for q, f in summary["exponents"].items():
        th = summary["theory_weak"][q]
        if f is None:
            lines.append(f"{q:<13}{'n/a':>10}{'':>9}{'':>9}{th:>9.4f}")
        else:
            lo, hi = f["fit_range"]
            lines.append(f"{q:<13}{f['exponent']:>10.4f}{f['stderr']:>9.4f}{f['systematic']:>9.4f}"
                         f"{th:>9.4f}   {lo:.0f}-{hi:.0f}")
    t = summary["timings"]
    lines.append(f"time: LAMMPS {t['engine_s']:.2f} s, reference {t['reference_s']:.2f} s, "
                 f"overhead {t['overhead_s']:.2f} s, total {t['total_s']:.2f} s")
    return "\n".join(lines)


def _run_options(p):
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--accept-precision", dest="accept_precision", type=_number, default=None,
                   help="run with LAMMPS even where its rounding is predicted beyond the "
                        "cross-check's tolerance, up to this relative precision; the "
                        "cross-check is then reported unresolved, never passed")


def _run_prepare(args):
    pl, _ = prepared(scene_from_args(args), args.accept_precision)
    return pl, _out(args, replace=True)


def _run(args, context) -> int:
    from . import store
    from .jobs import run
    pl, out = context
    rec = run.run_scene(pl, out, progress=_progress(args), accept_precision=args.accept_precision)
    if not rec.ok:
        print(f"granchain: {flags_in(rec.message)}", file=sys.stderr)
        if args.json and rec.status == "crosscheck_failed":
            print(store.json_text(rec.summary()), end="")
        return 1
    print(store.json_text(rec.summary()) if args.json else _report(rec), end="\n" * (not args.json))
    return 0


def _deck_options(p):
    p.add_argument("--out", required=True, help="folder for the deck's files")


def _deck_prepare(args):
    scene = scene_from_args(args)
    return prepared(scene), _out(args, replace=True)


def _deck(args, context) -> int:
    from . import store
    from .engines import deck
    (pl, lay), out = context
    with store.staging(out) as tmp:
        deck.write(pl, tmp, lay=lay)
        store.publish(tmp, out)
    print(out / deck.INPUT)
    return 0


def _sweep_options(p):
    p.add_argument("--out", required=True, help="sweep folder")


def _sweep_prepare(args):
    from .jobs import sweep
    _where(args)
    scenes = sweep_from_args(args)
    if args.dry_run:
        return scenes, None
    return scenes, _out(args, index=sweep.INDEX_JSON)


def _sweep_like(job, out, summary) -> int:
    """Run a sweep-backed job; report failed scenes; exit 1 if any, 130 if interrupted."""
    try:
        failures, line = summary(job())
    except KeyboardInterrupt:
        print(f"granchain: interrupted; finished scenes are kept in {out}", file=sys.stderr)
        return 130
    for entry in failures:
        print(f"granchain: scene {entry['key']} failed: {flags_in(entry['error'] or entry['status'])}",
              file=sys.stderr)
    print(line)
    return 1 if failures else 0


def _sweep(args, context) -> int:
    from .jobs import sweep
    scenes, out = context
    if args.dry_run:
        return _dry_run(args.cluster_spec)
    def line(res):
        count = {s: sum(e["source"] == s for e in res.entries) for s in ("computed", "shared", "cached")}
        return (res.failures, f"{out / sweep.INDEX_CSV}  ({len(res.entries)} scenes: "
                              f"{count['computed']} computed, {count['shared']} computed by another "
                              f"sweep, {count['cached']} reused, {len(res.failures)} failed)")

    return _sweep_like(lambda: sweep.run(scenes, out, jobs=args.jobs, quiet=args.quiet,
                                         scheduler=args.scheduler, cluster=args.cluster_spec),
                       out, line)


def _reproduce_options(p):
    p.add_argument("--quick", action="store_true",
                   help="the same pipeline on 1000-grain chains (a few minutes)")
    p.add_argument("--out", default=None,
                   help="output folder (default results/paper, or results/paper-quick)")
    p.add_argument("--decks", default="lammps_inputs",
                   help="where the canonical scenes' decks go (default lammps_inputs; "
                        "not written with --quick)")
    p.add_argument("--grains", type=_number, default=None,
                   help="chain length of every scene (default 3000, or 1000 with --quick); "
                        "decks are written only for the default")


def _chain_length(args, scenes, what: str) -> None:
    """Refuse ``--grains`` if it is no chain length or some of ``scenes()`` (the
    job's scenes with that length) cannot take it."""
    if args.grains is None:
        return
    Scene(grains=args.grains)   # refused here if it is no chain length
    try:
        for s in scenes():
            prepared(s)
    except InputError as exc:
        raise InputError("grains", args.grains, f"a scene of {what} refuses it ({exc})") from None


def _reproduce_prepare(args):
    """Refuse what would stop ``reproduce`` part-way: a chain length that some
    scene of the plan cannot take, a deck folder that cannot be replaced."""
    from . import store
    from .jobs import paper, sweep
    _where(args)
    if args.dry_run:
        return None
    args.out = args.out or ("results/paper-quick" if args.quick else "results/paper")
    _chain_length(args, lambda: paper.figures_for(args.quick, args.grains).scenes(),
                  "the paper's plan")
    if not args.quick and paper.figures_for(False, args.grains) == paper.FULL:
        for name in paper.CANONICAL_DECKS:
            try:
                store.check_writable(Path(args.decks) / name, replace=True, create=False)
            except InputError as exc:
                raise InputError("decks", args.decks, f"{exc.value}: {exc.allowed}") from None
    return _out(args, index=sweep.INDEX_JSON)


def _reproduce(args, out) -> int:
    from .jobs import paper
    if args.dry_run:
        return _dry_run(args.cluster_spec)

    def job():
        return paper.reproduce(out, quick=args.quick, jobs=args.jobs,
                               decks=None if args.quick else args.decks, quiet=args.quiet,
                               grains=args.grains, scheduler=args.scheduler,
                               cluster=args.cluster_spec)

    return _sweep_like(job, out, lambda res: (
        res["failures"], f"{out / 'README.md'}  ({res['scenes']} scenes: {res['computed']} computed, "
        f"{res['cached']} reused, {res['failed']} failed; {res['wall_s'] / 60:.1f} min)"))


def _asymptotics_options(p):
    p.add_argument("--quick", action="store_true",
                   help="the same study on 1200-grain chains (under a minute on two free cores), "
                        "for tests")
    p.add_argument("--out", default="results/asymptotics",
                   help="output folder (default results/asymptotics)")
    p.add_argument("--grains", type=_number, default=None,
                   help="length of the long chains (default 100000, or 1200 with --quick)")


def _asymptotics_prepare(args):
    """Refuse what would stop the study part-way: a chain length some of its
    scenes cannot take, a folder it may not write into."""
    from .jobs import asymptotics
    _where(args)
    if args.dry_run:
        return None
    _whole("grains", args.grains, 100)
    _chain_length(args, lambda: asymptotics.study_for(args.quick, args.grains).scenes(),
                  "the study")
    return _out(args, index=asymptotics.INDEX)


def _asymptotics(args, out) -> int:
    from .jobs import asymptotics
    if args.dry_run:
        return _dry_run(args.cluster_spec)

    def job():
        return asymptotics.run(out, quick=args.quick, grains=args.grains, jobs=args.jobs,
                               quiet=args.quiet, scheduler=args.scheduler,
                               cluster=args.cluster_spec)

    return _sweep_like(job, out, lambda res: (
        [{"key": e["key"], "error": e.get("message"), "status": e["status"]}
         for e in res["failures"]],
        f"{out / 'README.md'}  ({res['scenes']} scenes: {res['computed']} computed, "
        f"{res['cached']} reused, {len(res['failures'])} failed; {res['wall_s'] / 60:.1f} min)"))


def _published(job, out):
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


def _bench_options(p):
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    p.add_argument("--smoke", action="store_true",
                   help="a short version on tiny chains (a minute), for CI")
    p.add_argument("--repeats", type=_number, default=None,
                   help="timed runs per configuration after the warm-up, best kept "
                        "(default 2, 1 with --smoke)")
    p.add_argument("--scenes", default=None, help="comma-separated subset of the benchmark scenes")
    p.add_argument("--no-mpi", dest="mpi", action="store_false",
                   help="skip the serial against mpiexec -n 2 comparison")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="details: convergence of each scene's reference solution")
    p.add_argument("--dask", action="store_true",
                   help="only this: a grid of scenes through the Dask local cluster against the "
                        "process pool sweeps used before (default --out results/dask)")


def _bench_prepare(args):
    from .jobs import bench
    if args.dask and args.out == "results/bench":
        args.out = "results/dask"
    table = bench.SMOKE_SCENES if args.smoke else bench.SCENES
    _whole("repeats", args.repeats)
    if args.scenes is not None:
        args.scenes = args.scenes.split(",")
        unknown = [n for n in args.scenes if n not in table]
        if unknown:
            raise InputError("scenes", unknown[0], f"expected some of {', '.join(table)}")
    return _out(args, replace=True)


def _bench(args, out) -> int:
    from .jobs import bench
    if args.dask:
        summary, code = _published(lambda: bench.dask_against_pool(
            out, smoke=args.smoke, repeats=args.repeats, progress=lambda m: print(m, flush=True)),
            out)
        if summary is None:
            return code
        print(f"{out / 'summary.json'}: Dask {summary['dask_s']:.1f} s, process pool "
              f"{summary['pool_s']:.1f} s ({summary['dask_over_pool']:.2f})")
        return 0
    summary, code = _published(lambda: bench.run(
        out, smoke=args.smoke, repeats=args.repeats, scenes=args.scenes, with_mpi=args.mpi,
        verbose=args.verbose, progress=lambda m: print(m, flush=True)), out)
    if summary is None:
        return code
    held = all(b["holds"] for b in summary["budget_check"].values())
    print(f"{out / 'summary.json'}: {len(summary['work_precision'])} points, tailored against "
          f"naive {summary['tailored_vs_naive_speedup']:.1f}x, reference against LAMMPS "
          f"{summary['reference_vs_lammps_throughput']:.2f}x, default tolerance "
          f"{'holds' if held else 'FAILS'} on every scene")
    return 0 if held else 1


def _stress_options(p):
    p.add_argument("--out", default="results/stability",
                   help="output folder (default results/stability)")
    p.add_argument("--smoke", action="store_true",
                   help="a small map and short runs (a minute), for CI")
    p.add_argument("--engines", default=None,
                   help="comma-separated subset of lammps, verlet, yoshida4, gear3 (default all)")
    p.add_argument("--drift-steps", dest="drift_steps", type=_number, default=None,
                   help="steps of each energy-drift run (default 1000000, 20000 with --smoke)")


def _stress_prepare(args):
    from .jobs import stress
    args.engines = stress.parse_engines(args.engines)
    _whole("drift_steps", args.drift_steps, 100, 10**8)
    return _out(args, replace=True)


def _stress(args, out) -> int:
    from .jobs import stress
    summary, code = _published(lambda: stress.run(
        out, smoke=args.smoke, engines=args.engines, drift_steps=args.drift_steps,
        progress=_progress(args)), out)
    if summary is None:
        return code
    print(stress.report(summary, out))
    return 0 if summary["chosen_step_inside"] else 1


def _precision_options(p):
    p.add_argument("--out", default="results/asymptotics",
                   help="output folder of lammps_precision.csv and .png (default "
                        "results/asymptotics)")
    p.add_argument("--quick", action="store_true", help="a small grid (under a minute)")


def _precision_prepare(args):
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError("out", args.out, "expected a folder")
    return out


def _precision(args, out) -> int:
    from .jobs import precision
    rows, code = _published(lambda: precision.measure(out, quick=args.quick,
                                                      progress=_progress(args)), out)
    if rows is None:
        return code
    ratios = [r["ratio"] for r in rows]
    print(f"{out / precision.CSV}: {len(rows)} points, measured / predicted "
          f"{min(ratios):.2g} to {max(ratios):.2g}")
    return 0


def _verify_options(p):
    p.add_argument("dir", metavar="DIR", help="a run folder or a sweep (or reproduce) folder")


def _verify_prepare(args):
    from . import verify
    verify.kind(args.dir)     # refused here if it is neither
    return Path(args.dir)


def _verify(args, folder) -> int:
    from . import verify
    found, count = verify.verify(folder)
    for line in found:
        print(line)
    runs = f"{count} run folder{'s' * (count != 1)}"
    print(f"{folder}: {len(found)} finding{'s' * (len(found) != 1)} in {runs}" if found
          else f"{folder}: intact ({runs} checked)", file=sys.stderr)
    return 1 if found else 0


@dataclasses.dataclass(frozen=True)
class Command:
    """One subcommand: help, description, parents (shared options), its own
    options, ``prepare(args)`` (every check; raises InputError; returns what
    ``run`` needs) and ``run(args, context) -> exit status``."""

    help: str
    description: str
    parents: tuple
    options: object
    prepare: object
    run: object


COMMANDS = {
    "run": Command("run one scene end to end",
                   "Run one scene: deck, LAMMPS, cross-check, exponents, plots.",
                   ("scene", "quiet"), _run_options, _run_prepare, _run),
    "deck": Command("write a scene's standalone LAMMPS deck only",
                    "Write the deck (input, data, table, snapshot schedule) that 'run' would "
                    "run, for lmp -in.", ("scene",), _deck_options, _deck_prepare, _deck),
    "sweep": Command("run a grid of scenes, in parallel, resumable",
                     "Run every combination of the given values. Any numeric option takes "
                     "a,b,c or lo:hi:n (n log-spaced values). Finished scenes are kept; "
                     "rerunning computes only what is missing.",
                     ("axes", "jobs", "quiet"), _sweep_options, _sweep_prepare, _sweep),
    "reproduce": Command("the paper's figures and tables (the main job)",
                         "Run every scene of the paper's Figs. 1-4 (reusing stored ones) and "
                         "write figures, tables and a README comparing with the paper and the "
                         "theory.", ("jobs", "quiet"), _reproduce_options, _reproduce_prepare,
                         _reproduce),
    "asymptotics": Command("local exponents down chains of 1e5 grains, beyond the paper",
                           "Run long chains (the reference, LAMMPS alongside on shorter ones) for "
                           "p = 1.2, 1.5, 2 at v_i = 1e-3 and 1e-5 (reusing stored scenes) and "
                           "write the local exponents against depth, the leading front's test, "
                           "the displacement peak's definitions and the fit ranges that "
                           "reproduce the paper, with a README.", ("jobs", "quiet"),
                           _asymptotics_options, _asymptotics_prepare, _asymptotics),
    "bench": Command("work-precision benchmark: run time against error",
                     "Solve each benchmark scene to convergence, then time every configuration "
                     "(tables, lepton, step, dump interval, in-house schemes) against its error; "
                     "also the tailored deck against a naive one, throughput, batching and MPI. "
                     "One line per configuration.", (), _bench_options, _bench_prepare, _bench),
    "stress": Command("stability map, energy drift and scale test",
                      "Find the largest stable time step over p and v_i for LAMMPS and each "
                      "in-house scheme, set it beside the scene's own step; track the energy "
                      "over long runs; time a 1e5-grain run.", ("quiet",), _stress_options,
                      _stress_prepare, _stress),
    "precision": Command("LAMMPS's rounding error against its prediction",
                         "Map LAMMPS's difference from the reference over chain length and "
                         "impulse (short runs) against the cross-check's rounding floor.",
                         ("quiet",), _precision_options, _precision_prepare, _precision),
    "verify": Command("check a stored run or sweep folder against its manifests",
                      "Check every file of a run folder, or of every scene of a sweep folder and "
                      "its index, against its manifest (sizes, sha256) and the files against each "
                      "other (statuses, fits, indexes); one line per finding; exit 0 only if "
                      "all is intact.", (), _verify_options, _verify_prepare, _verify),
}


def build_parser() -> argparse.ArgumentParser:
    parents = {"scene": _scene_parent(axes=False), "axes": _scene_parent(axes=True),
               "quiet": _quiet_parent(), "jobs": _jobs_parent()}
    parser = _Parser(prog="granchain", description="Waves in granular chains in LAMMPS, "
                     "cross-checked against an in-house integrator (Phys. Rev. E 63, 061310).")
    parser.add_argument("--version", action="version", version=f"granchain {__version__}")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.description,
                           parents=[parents[k] for k in cmd.parents])
        cmd.options(p)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    cmd = COMMANDS[args.command]
    try:
        context = cmd.prepare(args)
    except InputError as exc:
        print(_refusal(exc), file=sys.stderr)
        return 2
    try:
        return cmd.run(args, context)
    except KeyboardInterrupt:
        print("granchain: interrupted; earlier results are untouched", file=sys.stderr)
        return 130
    except OSError as exc:     # a full disk, a read-only folder, no locks: the path and why
        from . import store
        print(f"granchain: {store.failure(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
