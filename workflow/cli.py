"""The ``granchain`` command: a thin layer over the library.

Errors go to stderr as one line, ``granchain: <option>: <what is wrong>``;
bad input exits with status 2 before anything runs or is written, a failed run
(LAMMPS error, cross-check beyond tolerance) with status 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
from pathlib import Path

from .errors import CrossCheckError, EngineError, InputError
from .scene import ENGINES, PAIRS, TABLE_SPACINGS, TABLE_STYLES, Scene

DEFAULT_OUT = "granchain-run"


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
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if math.isinf(value) and "inf" not in text.lower():
        raise argparse.ArgumentTypeError(f"expected a number of magnitude below 1.8e308, got {text!r}")
    return value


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
}


def _grains(text: str):
    return "auto" if text == "auto" else _number(text)


def _option(field: str) -> str:
    return "--" + field.replace("_", "-")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="granchain", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    run = sub.add_parser("run", help="run one scene end to end",
                         description="Run one scene: deck, LAMMPS, cross-check, exponents, plots.")
    deck_cmd = sub.add_parser("deck", help="write a scene's standalone LAMMPS deck only",
                              description="Write the deck (input, data, table, snapshot "
                                          "schedule) that 'run' would run, for lmp -in.")
    sweep = sub.add_parser("sweep", help="run a grid of scenes, in parallel, resumable",
                           description="Run every combination of the given values. Any numeric "
                                       "option takes a,b,c or lo:hi:n (n log-spaced values). "
                                       "Finished scenes are kept; rerunning computes only what "
                                       "is missing.")
    repro = sub.add_parser("reproduce", help="the paper's figures and tables (the main job)",
                           description="Run every scene of the paper's Figs. 1-4 (reusing stored "
                                       "ones) and write figures, tables and a README comparing "
                                       "with the paper and the theory.")
    repro.add_argument("--quick", action="store_true",
                       help="the same pipeline on 1000-grain chains (a few minutes)")
    repro.add_argument("--out", default=None,
                       help="output folder (default results/paper, or results/paper-quick)")
    repro.add_argument("--decks", default="lammps_inputs",
                       help="where the canonical scenes' decks go (default lammps_inputs; "
                            "not written with --quick)")
    repro.add_argument("--grains", type=_number, default=None,
                       help="chain length of every scene (default 3000, or 1000 with --quick); "
                            "decks are written only for the default")
    repro.add_argument("--jobs", type=_number, default=None,
                       help="scenes run at once (default: one per core)")
    repro.add_argument("--quiet", action="store_true", help="no progress on stderr")
    bench = sub.add_parser("bench", help="work-precision benchmark: run time against error",
                           description="Solve each benchmark scene to convergence, then time "
                                       "every configuration (tables, lepton, step, dump interval, "
                                       "in-house schemes) against its error; also the tailored "
                                       "deck against a naive one, throughput, batching and MPI. "
                                       "One line per configuration.")
    bench.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    bench.add_argument("--smoke", action="store_true",
                       help="a short version on tiny chains (a minute), for CI")
    bench.add_argument("--repeats", type=_number, default=None,
                       help="timed runs per configuration after the warm-up, best kept "
                            "(default 2, 1 with --smoke)")
    bench.add_argument("--scenes", default=None,
                       help="comma-separated subset of the benchmark scenes")
    bench.add_argument("--no-mpi", dest="mpi", action="store_false",
                       help="skip the serial against mpiexec -n 2 comparison")
    bench.add_argument("-v", "--verbose", action="store_true",
                       help="details: convergence of each scene's reference solution")
    stress = sub.add_parser("stress", help="stability map, energy drift and scale test",
                            description="Find the largest stable time step over p and v_i for "
                                        "LAMMPS and each in-house scheme, set it beside the "
                                        "scene's own step; track the energy over long runs; "
                                        "time a 1e5-grain run.")
    stress.add_argument("--out", default="results/stability",
                        help="output folder (default results/stability)")
    stress.add_argument("--smoke", action="store_true",
                        help="a small map and short runs (a minute), for CI")
    stress.add_argument("--engines", default=None,
                        help="comma-separated subset of lammps, verlet, yoshida4, gear3 "
                             "(default all)")
    stress.add_argument("--drift-steps", dest="drift_steps", type=_number, default=None,
                        help="steps of each energy-drift run (default 1000000, 20000 with --smoke)")
    stress.add_argument("--quiet", action="store_true", help="no progress on stderr")
    for p in (run, deck_cmd):
        _scene_options(p)
    _scene_options(sweep, axes=True)
    sweep.add_argument("--out", required=True, help="sweep folder")
    sweep.add_argument("--jobs", type=_number, default=None,
                       help="scenes run at once (default: one per core)")
    sweep.add_argument("--quiet", action="store_true", help="no progress on stderr")
    run.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    run.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    run.add_argument("--quiet", action="store_true", help="no progress on stderr")
    deck_cmd.add_argument("--out", required=True, help="folder for the deck's files")
    return parser


def _scene_options(run, axes: bool = False):
    for field, text in OPTIONS.items():
        kind = str if axes else (_grains if field == "grains" else _number)
        run.add_argument(_option(field), dest=field, type=kind, default=None,
                         help=text + (" ; a,b,c or lo:hi:n" if axes else ""))
    run.add_argument("--engine", choices=ENGINES, default=None,
                     help="lammps (cross-checked against the reference) or reference alone")
    run.add_argument("--table-style", dest="table_style", choices=TABLE_STYLES, default=None,
                     help="LAMMPS table interpolation (default spline)")
    run.add_argument("--table-spacing", dest="table_spacing", choices=TABLE_SPACINGS, default=None,
                     help="knots of the written table, even in r**2 or in r (default rsq)")
    run.add_argument("--pair", choices=PAIRS, default=None,
                     help="table (default) or lepton, the analytic law without a table (slower)")
    run.add_argument("--literal-deck", action="store_true",
                     help="write the deck with the real diameter (coordinates up to N*D0, "
                          "more rounding) instead of the compact, equivalent geometry")


INTEGER_FIELDS = {f.name for f in dataclasses.fields(Scene) if f.type in ("int", "int | None")}


def scene_from_args(args, axes: dict | None = None) -> Scene:
    fields = {f.name for f in dataclasses.fields(Scene)}
    given = {k: v for k, v in vars(args).items() if k in fields and v is not None}
    if given.get("grains") == "auto":
        given["grains"] = None
    if args.literal_deck:
        given["compact_deck"] = False
    given.update({k: v[0] for k, v in (axes or {}).items()})
    try:
        return Scene(**given)
    except InputError as exc:
        raise InputError(_option(exc.option), exc.value, exc.allowed) from None


def sweep_from_args(args) -> list[Scene]:
    """The sweep's scenes; every value of every axis is checked before any runs."""
    from . import sweep
    axes = {}
    for field in OPTIONS:
        text = getattr(args, field)
        if text is not None:
            try:
                axes[field] = sweep.parse_axis(_option(field), text, field in INTEGER_FIELDS)
            except InputError as exc:
                raise InputError(_option(field), exc.value, exc.allowed) from None
    base = scene_from_args(argparse.Namespace(**{**vars(args), **{f: None for f in axes}}), axes)
    varying = {k: v for k, v in axes.items() if len(v) > 1}
    try:
        return sweep.expand(base, varying)
    except InputError as exc:
        raise InputError(_option(exc.option), exc.value, exc.allowed) from None


def _report(summary: dict) -> str:
    lines = [f"status: {summary['status']}   out: {summary['files']['scene'].rsplit('/', 1)[0]}"]
    cc = summary["crosscheck"]
    if cc.get("max_rel_velocity_diff") is not None:
        lines.append(f"cross-check: max |dv|/max|v| = {cc['max_rel_velocity_diff']:.2e} "
                     f"(tolerance {cc['tolerance']:g}, {cc['status']})")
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


def _sweep_like(job, out, summary) -> int:
    """Run a sweep-backed job; report failed scenes; exit 1 if any, 130 if interrupted."""
    try:
        failures, line = summary(job())
    except KeyboardInterrupt:
        print(f"granchain: interrupted; finished scenes are kept in {out}", file=sys.stderr)
        return 130
    for entry in failures:
        print(f"granchain: scene {entry['key']} failed: {entry['error']}", file=sys.stderr)
    print(line)
    return 1 if failures else 0


def _run_sweep(scenes, out, args) -> int:
    from . import sweep
    return _sweep_like(lambda: sweep.run(scenes, out, jobs=args.jobs, quiet=args.quiet), out,
                       lambda res: (res.failed, out / sweep.INDEX_CSV))


def _reproduce(out, args) -> int:
    from . import paper

    def job():
        return paper.reproduce(out, quick=args.quick, jobs=args.jobs,
                               decks=None if args.quick else args.decks, quiet=args.quiet,
                               grains=args.grains)

    return _sweep_like(job, out, lambda res: (
        res["failures"], f"{out / 'README.md'}  ({res['scenes']} scenes: {res['computed']} computed, "
        f"{res['cached']} reused, {res['failed']} failed; {res['wall_s'] / 60:.1f} min)"))


def _published(job, out):
    """Run a job that publishes ``out`` whole at its end: (its result, None), or
    (None, exit status) after one line on stderr when an engine fails (1) or
    the user interrupts it (130)."""
    try:
        return job(), None
    except EngineError as exc:
        print(f"granchain: {exc}", file=sys.stderr)
        return None, 1
    except KeyboardInterrupt:
        print(f"granchain: interrupted; {out} is untouched", file=sys.stderr)
        return None, 130


def _bench(out, args) -> int:
    from . import bench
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


def _stress(out, args) -> int:
    from . import stability
    progress = (lambda m: None) if args.quiet else (lambda m: print(f"granchain: {m}", file=sys.stderr))
    summary, code = _published(lambda: stability.run(
        out, smoke=args.smoke, engines=args.engines, drift_steps=args.drift_steps,
        progress=progress), out)
    if summary is None:
        return code
    print(stability.report(summary, out))
    return 0 if summary["chosen_step_inside"] else 1


def _write_deck(scene: Scene, out) -> int:
    from . import deck, store
    with store.staging(out) as tmp:
        for name, text in deck.build(scene).items():
            (tmp / name).write_text(text)
        store.publish(tmp, out)
    print(out / deck.INPUT)
    return 0


def _check_reproduce(args) -> None:
    """Refuse what would stop ``reproduce`` part-way: a chain length that some
    scene of the plan cannot take, a deck folder that cannot be replaced."""
    from . import paper, store
    args.out = args.out or ("results/paper-quick" if args.quick else "results/paper")
    if args.grains is not None:
        try:
            Scene(grains=args.grains)   # refused here if it is no chain length
            paper.plan_for(args.quick, args.grains).scenes()
        except InputError as exc:
            if exc.option == "grains":
                raise InputError("--grains", exc.value, exc.allowed) from None
            raise InputError("--grains", args.grains,
                             f"a scene of the paper's plan refuses it ({exc})") from None
    if not args.quick and paper.plan_for(False, args.grains) == paper.FULL:
        for name in paper.CANONICAL_DECKS:
            try:
                store.check_writable(Path(args.decks) / name, replace=True, create=False)
            except InputError as exc:
                raise InputError("--decks", args.decks, f"{exc.value}: {exc.allowed}") from None


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        if args.command in ("sweep", "reproduce"):
            if args.jobs is not None and (not isinstance(args.jobs, int) or args.jobs < 1):
                raise InputError("--jobs", args.jobs, "expected a whole number >= 1")
        if args.command == "stress":
            from . import stability
            args.engines = stability.parse_engines(args.engines)
            if args.drift_steps is not None and (not isinstance(args.drift_steps, int)
                                                 or not 100 <= args.drift_steps <= 10**8):
                raise InputError("--drift-steps", args.drift_steps,
                                 "expected a whole number from 100 to 100000000")
        if args.command == "bench":
            from . import bench
            table = bench.SMOKE_SCENES if args.smoke else bench.SCENES
            if args.repeats is not None and (not isinstance(args.repeats, int) or args.repeats < 1):
                raise InputError("--repeats", args.repeats, "expected a whole number >= 1")
            if args.scenes is not None:
                args.scenes = args.scenes.split(",")
                unknown = [n for n in args.scenes if n not in table]
                if unknown:
                    raise InputError("--scenes", unknown[0], f"expected some of {', '.join(table)}")
        elif args.command == "reproduce":
            _check_reproduce(args)
        elif args.command == "sweep":
            scenes = sweep_from_args(args)
        elif args.command in ("run", "deck"):
            scene = scene_from_args(args)
        from . import pipeline, store, sweep
        out = store.check_writable(
            args.out, replace=args.command in ("run", "deck", "bench", "stress"),
            index=sweep.INDEX_JSON if args.command in ("sweep", "reproduce") else None,
            create=False)
    except InputError as exc:
        print(f"granchain: {exc}", file=sys.stderr)
        return 2
    if args.command == "bench":
        return _bench(out, args)
    if args.command == "stress":
        return _stress(out, args)
    if args.command == "sweep":
        return _run_sweep(scenes, out, args)
    if args.command == "reproduce":
        return _reproduce(out, args)
    if args.command == "deck":
        return _write_deck(scene, out)
    progress = (lambda msg: None) if args.quiet else (lambda msg: print(f"granchain: {msg}", file=sys.stderr))
    try:
        result = pipeline.run_scene(scene, out, progress=progress)
    except CrossCheckError as exc:
        print(f"granchain: cross-check failed: {exc}", file=sys.stderr)
        if args.json and getattr(exc, "result", None) is not None:
            print(store.json_text(exc.result.summary), end="")
        return 1
    except EngineError as exc:
        print(f"granchain: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("granchain: interrupted; earlier results are untouched", file=sys.stderr)
        return 130
    if args.json:
        print(store.json_text(result.summary), end="")
    else:
        print(_report(result.summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
