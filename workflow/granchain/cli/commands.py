"""The commands: each a row of ``COMMANDS`` with its options, ``prepare``
(every check, before anything runs) and ``run`` (the library call)."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

from . import calibration, folders, modes, spectra, spectrum, views
from .options import (DEFAULT_OUT, dry_run, published, flags_in, number_option, out_folder,
                      prepared, progress_printer, scene_from_args, sweep_from_args, where, whole)
from ..errors import InputError
from ..model import dissipation
from ..model.scene import Scene


def _report(rec) -> str:
    summary = rec.summary()
    lines = [f"status: {rec.status}   out: {rec.out}"]
    cc = summary["crosscheck"]
    if cc.get("max_rel_velocity_diff") is not None:
        lines.append(f"cross-check: max |dv|/max|v| = {cc['max_rel_velocity_diff']:.2e} "
                     f"(tolerance {cc['tolerance']:g}, {cc['status']}"
                     + (f": resolves {cc['resolution']:.2g}" if cc["status"] == "unresolved" else "")
                     + ")")
    if rec.inputs.get("drive") is not None:       # no leading pulse: its spectra say it
        lines.append(f"driven ({rec.inputs['drive']['kind']}): granchain spectrum {rec.out}")
    else:
        lines += _exponent_lines(summary)
    t = summary["timings"]
    lines.append(f"time: LAMMPS {t['engine_s']:.2f} s, reference {t['reference_s']:.2f} s, "
                 f"overhead {t['overhead_s']:.2f} s, total {t['total_s']:.2f} s")
    return "\n".join(lines)


def _exponent_lines(summary) -> list[str]:
    lines = [f"{'quantity':<13}{'exponent':>10}{'stderr':>9}{'system.':>9}{'theory':>9}   fit range"]
    for q, f in summary["exponents"].items():
        th = summary["theory_weak"][q]
        if f is None:
            lines.append(f"{q:<13}{'n/a':>10}{'':>9}{'':>9}{th:>9.4f}")
        else:
            lo, hi = f["fit_range"]
            lines.append(f"{q:<13}{f['exponent']:>10.4f}{f['stderr']:>9.4f}{f['systematic']:>9.4f}"
                         f"{th:>9.4f}   {lo:.0f}-{hi:.0f}")
    return lines


def _run_options(p):
    p.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--accept-precision", dest="accept_precision", type=number_option, default=None,
                   help="run with LAMMPS even where its rounding is predicted beyond the "
                        "cross-check's tolerance, up to this relative precision; the "
                        "cross-check is then reported unresolved, never passed")
    p.add_argument("--deck-files", action="store_true",
                   help="with --engine reference: write the LAMMPS deck too (in.granchain, "
                        "its data and table), to run it later")
    p.add_argument("--animate", action="store_true",
                   help="write animation.gif too: the trajectory kept with --trajectory, "
                        "else the snapshots")


def _run_prepare(args):
    prep = prepared(scene_from_args(args), args.accept_precision)
    if args.deck_files:                     # a reference run's LAMMPS deck, written too
        dissipation.check_lammps(prep.plan.damping, prep.scene.p)
    out = out_folder(args, replace=True)
    if prep.scene.engine == "lammps":
        from ..engines.lammps.text import check_folder
        check_folder(out)
    return prep, out


def _run(args, context) -> int:
    from .. import store
    from ..jobs import run
    prep, out = context
    rec = run.run(prep, out, progress=progress_printer(args), deck_files=args.deck_files,
                  animate=args.animate)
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
    prep = prepared(scene_from_args(args))
    dissipation.check_lammps(prep.plan.damping, prep.scene.p)
    return prep, out_folder(args, replace=True)


def _deck(args, context) -> int:
    from .. import store
    from ..engines.lammps import deck, names
    prep, out = context
    with store.staging(out) as tmp:
        deck.write(prep.plan, tmp, lay=prep.layout)
        store.publish(tmp, out)
    print(out / names.INPUT)
    return 0


def _sweep_options(p):
    p.add_argument("--out", required=True, help="sweep folder")
    p.add_argument("--plots", action="store_true",
                   help="draw each scene's figures (snapshots.png, peaks.png) too")
    p.add_argument("--deck-files", action="store_true",
                   help="write the LAMMPS deck of a reference-only scene too")
    p.add_argument("--animate", action="store_true",
                   help="write each scene's animation.gif too (its trajectory, kept with "
                        "--trajectory, else its snapshots)")
    p.add_argument("--plot", action="append", metavar="X:Y[:BY]",
                   help="draw column Y of the index against X, one curve per value of BY, into "
                        "OUT/plot_Y_vs_X[_by_BY].png (e.g. v_impulse:pulse_speed:precompression); "
                        "repeat for more")
    p.add_argument("--set", action="append", metavar="PATH=VALUES",
                   help="an axis over a field of the --scene file: grains[2].diameter=4 mm:8 mm:9, "
                        "striker.velocity=..., floor.material=brass,steel (segments counted from "
                        "1); repeat for more axes")


def _sweep_prepare(args):
    from ..jobs import sweep, table
    where(args)
    scenes = sweep_from_args(args)
    if args.plot:
        names, units = sweep.index_columns(scenes)
        for spec in args.plot:
            table.check_plot(spec, names, units)
    if args.cluster_spec is not None:
        sweep.check_memory(args.cluster_spec, scenes)
    if args.dry_run:
        return scenes, None
    return scenes, out_folder(args, index=sweep.INDEX_JSON)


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
    from ..jobs import sweep
    scenes, out = context
    if args.dry_run:
        return dry_run(args.cluster_spec)
    def line(res):
        count = {s: sum(e["source"] == s for e in res.entries) for s in ("computed", "shared", "cached")}
        return (res.failures, f"{out / sweep.INDEX_CSV}  ({len(res.entries)} scenes: "
                              f"{count['computed']} computed, {count['shared']} computed by another "
                              f"sweep, {count['cached']} reused, {len(res.failures)} failed)")

    def job():
        res = sweep.run(scenes, out, jobs=args.jobs, quiet=args.quiet, scheduler=args.scheduler,
                        cluster=args.cluster_spec, plots=args.plots, deck_files=args.deck_files,
                        animate=args.animate)
        if args.plot:
            from ..jobs import table
            index = table.read(out)
            for spec in args.plot:
                print(index.plot(spec))
        return res

    return _sweep_like(job, out, line)


def _reproduce_options(p):
    p.add_argument("--quick", action="store_true",
                   help="the same pipeline on 1000-grain chains (a few minutes)")
    p.add_argument("--out", default=None,
                   help="output folder (default results/paper, or results/paper-quick)")
    p.add_argument("--decks", default="lammps_inputs",
                   help="where the canonical scenes' decks go (default lammps_inputs; "
                        "not written with --quick)")
    p.add_argument("--grains", type=number_option, default=None,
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
    from .. import store
    from ..jobs import paper, sweep
    where(args)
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
    return out_folder(args, index=sweep.INDEX_JSON)


def _reproduce(args, out) -> int:
    from ..jobs import paper
    if args.dry_run:
        return dry_run(args.cluster_spec)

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
    p.add_argument("--grains", type=number_option, default=None,
                   help="length of the long chains (default 100000, or 1200 with --quick)")


def _asymptotics_prepare(args):
    """Refuse what would stop the study part-way: a chain length some of its
    scenes cannot take, a folder it may not write into."""
    from ..jobs import asymptotics
    where(args)
    if args.dry_run:
        return None
    whole("grains", args.grains, 100)
    _chain_length(args, lambda: asymptotics.study_for(args.quick, args.grains).scenes(),
                  "the study")
    return out_folder(args, index=asymptotics.INDEX)


def _asymptotics(args, out) -> int:
    from ..jobs import asymptotics
    if args.dry_run:
        return dry_run(args.cluster_spec)

    def job():
        return asymptotics.run(out, quick=args.quick, grains=args.grains, jobs=args.jobs,
                               quiet=args.quiet, scheduler=args.scheduler,
                               cluster=args.cluster_spec)

    return _sweep_like(job, out, lambda res: (
        [{"key": e["key"], "error": e.get("message"), "status": e["status"]}
         for e in res["failures"]],
        f"{out / 'README.md'}  ({res['scenes']} scenes: {res['computed']} computed, "
        f"{res['cached']} reused, {len(res['failures'])} failed; {res['wall_s'] / 60:.1f} min)"))


def _bench_options(p):
    p.add_argument("--out", default="results/bench", help="output folder (default results/bench)")
    p.add_argument("--smoke", action="store_true",
                   help="a short version on tiny chains (a minute), for CI")
    p.add_argument("--repeats", type=number_option, default=None,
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
    p.add_argument("--run", action="store_true",
                   help="only this: granchain run of the default scene, end to end, against "
                        "LAMMPS alone on its own deck and on the baseline weak deck, in turn "
                        "(--repeats rounds, default 5), and what a sweep keeps of a small "
                        "scene on disk, each against its budget (default --out "
                        "results/run-cost)")


def _bench_prepare(args):
    from ..jobs import bench
    if args.dask and args.run:
        raise InputError("run", True, "is a part of its own: give --dask or --run, not both")
    if args.out == "results/bench" and (args.dask or args.run):
        args.out = "results/dask" if args.dask else "results/run-cost"
    table = bench.SMOKE_SCENES if args.smoke else bench.SCENES
    whole("repeats", args.repeats)
    if args.scenes is not None:
        args.scenes = args.scenes.split(",")
        unknown = [n for n in args.scenes if n not in table]
        if unknown:
            raise InputError("scenes", unknown[0], f"expected some of {', '.join(table)}")
    return out_folder(args, replace=True)


def _bench(args, out) -> int:
    from ..jobs import bench
    if args.dask:
        summary, code = published(lambda: bench.dask_against_pool(
            out, smoke=args.smoke, repeats=args.repeats, progress=lambda m: print(m, flush=True)),
            out)
        if summary is None:
            return code
        print(f"{out / 'summary.json'}: Dask {summary['dask_s']:.1f} s, process pool "
              f"{summary['pool_s']:.1f} s ({summary['dask_over_pool']:.2f})")
        return 0
    if args.run:
        summary, code = published(lambda: bench.run_cost(
            out, repeats=args.repeats, progress=lambda m: print(m, flush=True)), out)
        if summary is None:
            return code
        r = summary["run_over_baseline_deck"]
        print(f"{out / 'README.md'}: run / baseline deck {r['median']:.3f} (median; smallest "
              f"{r['min']:.3f}), overhead / engine {summary['overhead_over_engine']['median']:.3f}, "
              f"a sweep's small scene {summary['tiny_scene']['disk_bytes'] / 1024:.0f} KiB on disk")
        return 0
    summary, code = published(lambda: bench.run(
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
    p.add_argument("--drift-steps", dest="drift_steps", type=number_option, default=None,
                   help="steps of each energy-drift run (default 1000000, 20000 with --smoke)")


def _stress_prepare(args):
    from ..jobs import stress
    args.engines = stress.parse_engines(args.engines)
    whole("drift_steps", args.drift_steps, 100, 10**8)
    return out_folder(args, replace=True)


def _stress(args, out) -> int:
    from ..jobs import stress
    summary, code = published(lambda: stress.run(
        out, smoke=args.smoke, engines=args.engines, drift_steps=args.drift_steps,
        progress=progress_printer(args)), out)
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
    from ..jobs import precision
    rows, code = published(lambda: precision.measure(out, quick=args.quick,
                                                      progress=progress_printer(args)), out)
    if rows is None:
        return code
    ratios = [r["ratio"] for r in rows]
    print(f"{out / precision.CSV}: {len(rows)} points, measured / predicted "
          f"{min(ratios):.2g} to {max(ratios):.2g}")
    return 0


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
    "calibrate": Command("fit a chain's parameters to measured sensor traces",
                         "Fit fields of a scene file (moduli, dissipation times, the striker's "
                         "speed, ...) to measured force or velocity traces with the compiled "
                         "reference; report values with errors and how far to trust them, the "
                         "data and model drawn, and the best model rerun in LAMMPS.",
                         ("quiet",), calibration.options, calibration.prepare, calibration.run),
    "animate": Command("animate a run: grain velocities over depth, frame by frame",
                       "Animate a run folder's trajectory (kept with --trajectory) or its "
                       "snapshots: the grains' velocity (or displacement) over depth, with the "
                       "time and the leading front's depth on each frame; GIF, or MP4 where "
                       "ffmpeg is found.", ("quiet",), views.animate_options,
                       views.animate_prepare, views.animate_run),
    "modes": Command("a chain's linear modes at rest and its pass bands",
                     "Linearise the scene's chain at rest, print its normal-mode frequencies "
                     "(Hz) and the pass bands of its repeated cell, which modes lie outside "
                     "them and which end localises them; no impulse needed.", ("scene",),
                     modes.options, modes.prepare, modes.run),
    "plot": Command("draw a run's space-time map",
                    "Draw velocity over depth and time (log depth where the chain is long), "
                    "each depth to its own largest speed, with theory's leading front over it.",
                    (), views.plot_options, views.plot_prepare, views.plot_run),
    "spectrum": Command("a run's spectra, transmission down the chain and band edges",
                        "Write RUN.spectrum/ beside a run folder: each probe's amplitude spectrum "
                        "(Hann window), the transmission from the drive (or the top probe) to "
                        "every probe over frequency and depth, the band edges measured on the "
                        "deepest probe and the theory's pass bands (spectrum.png, spectrum.json).",
                        (), spectrum.options, spectrum.prepare, spectrum.run),
    "spectra": Command("band edges, supratransmission in a dimer's gap, a graded chain's passing depth",
                       "Run driven chains as one sweep (reusing stored scenes) and write tables, "
                       "figures and a README: noise-driven band edges against the linear bands, "
                       "a gap sine's transmitted amplitude against its drive and the Geniet-Leon "
                       "estimate, and where sines pass in a chain under gravity.",
                       ("jobs", "quiet"), spectra.options, spectra.prepare, spectra.run),
    "export": Command("write a run's frames for viewers: extended XYZ, LAMMPS dump, netCDF",
                      "Write a run folder's trajectory (or snapshots) as an extended XYZ file "
                      "(OVITO, ASE, MDAnalysis), a LAMMPS text dump (OVITO, VMD) or a netCDF "
                      "file with dims (time, grain), velocities and displacements in float64 "
                      "and the units named.", ("quiet",), views.export_options,
                      views.export_prepare, views.export_run),
    "verify": Command("check a stored run or sweep folder against its manifests",
                      "Check every file of a run folder, or of every scene of a sweep folder and "
                      "its index, against its manifest (sizes, sha256) and the files against each "
                      "other (statuses, fits, indexes); a shared folder also against its "
                      "shared.json (what it keeps; what it leaves out need not be there); a "
                      "folder of result folders, each of them. One line per finding; exit 0 "
                      "only if all is intact.", (), folders.verify_options, folders.verify_prepare,
                      folders.verify_run),
    "share": Command("declare a results folder shared: what it keeps, what it leaves out",
                     "Write DIR/shared.json: every file DIR keeps with its size and sha256, what "
                     "it leaves out and why (scene caches, LAMMPS's dumps, decks: the same "
                     "policy in every folder), and the granchain version and commit that wrote "
                     "it; 'granchain verify DIR' then checks a copy of DIR (a clone) against it.",
                     (), folders.share_options, folders.share_prepare, folders.share_run),
}
