"""A run against its deck: ``granchain run`` of the default scene, end to end in
a process of its own as a user starts it, against LAMMPS alone on a deck of the
same scene.

Two decks, each run by the wheel's ``lmp`` in its own process:

- ``baseline``: the canonical weak deck (``lammps_inputs/weak``: p = 3/2,
  v = 1e-3, 3000 grains) as it stood at commit 071d250, kept unchanged in
  ``BASELINE`` so that the ratio has a fixed reference whatever later decks do;
- ``deck``: the deck the timed run itself wrote (in its folder), which is what
  LAMMPS's own work costs now.

The three go in turn, ``repeats`` times: this machine's speed drifts by tens of
per cent over minutes, which ratios of neighbours cancel and ratios of separate
bests need not. Each ratio is reported as the median and the smallest over the
repeats; the run's own phases (``timings.phases_s``, ``jobs.run.PHASES``) as
medians, with the process's start (imports, the command line) and end
(record, publishing) as what its wall time holds beyond ``timings.total_s``.

Beside them, what a sweep keeps of a small scene (``footprint``), and each
figure against its budget (``BUDGETS``); docs/speed.md says where each stands
and why.
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import tarfile
import time
from pathlib import Path

import numpy as np

from ...engines import registry
from ..run import PHASES
from .footprint import footprint

BASELINE = Path(__file__).with_name("baseline-weak-deck.tar.xz")
BASELINE_COMMIT = "071d250"
RUN = ["run", "--quiet", "--json"]        # the default scene, as a user types it
# what a run and a small scene are meant to cost, at most: the run's wall time over the
# baseline deck's and its overhead over its engine time (medians over the rounds), and the
# small scene's folder on disk in KiB, as ``du -sk`` counts it
BUDGETS = {"run_over_baseline_deck": 1.0, "overhead_over_engine": 0.15, "tiny_scene_kib": 100}


def _run(out: Path) -> tuple[float, dict]:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "granchain", *RUN, "--out", str(out)],
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise RuntimeError(f"granchain run failed: {res.stderr.strip()[-400:]}")
    return wall, json.loads(res.stdout)


def end_to_end(work: Path, repeats: int = 5, progress=print) -> dict:
    """The run against the two decks (see the module), ``repeats`` rounds."""
    base = work / "baseline"
    with tarfile.open(BASELINE) as tar:
        tar.extractall(work, filter="data")
    (work / "weak").rename(base)
    rows = []
    for k in range(repeats):
        baseline_s = registry.lammps().run_written(base)
        run_s, rec = _run(work / "run")
        deck_s = registry.lammps().run_written(work / "run", log_name="log.bench")
        t = rec["timings"]
        rows.append({"baseline_deck_s": baseline_s, "deck_s": deck_s, "run_s": run_s,
                     "engine_s": t["engine_s"], "reference_s": t["reference_s"],
                     "overhead_s": t["overhead_s"], "total_s": t["total_s"],
                     "process_s": run_s - t["total_s"], "phases_s": t["phases_s"],
                     "crosscheck": rec["crosscheck"]["status"]})
        progress(f"  round {k + 1}/{repeats}: baseline deck {baseline_s:.2f} s, run {run_s:.2f} s "
                 f"({run_s / baseline_s:.3f}x), its deck {deck_s:.2f} s, overhead/engine "
                 f"{t['overhead_s'] / t['engine_s']:.3f}")

    def ratio(a, b):
        r = np.array([row[a] / row[b] for row in rows])
        return {"median": float(np.median(r)), "min": float(r.min()), "max": float(r.max())}

    med = {key: float(np.median([row[key] for row in rows]))
           for key in ("baseline_deck_s", "deck_s", "run_s", "engine_s", "reference_s",
                       "overhead_s", "total_s", "process_s")}
    phases = {name: float(np.median([row["phases_s"][name] for row in rows])) for name in PHASES}
    return {"baseline_commit": BASELINE_COMMIT, "command": ["granchain", *RUN],
            "repeats": repeats, "rounds": rows, "median_s": med, "phases_median_s": phases,
            "phases": PHASES,
            "run_over_baseline_deck": ratio("run_s", "baseline_deck_s"),
            "deck_over_baseline_deck": ratio("deck_s", "baseline_deck_s"),
            "overhead_over_engine": ratio("overhead_s", "engine_s"),
            "crosscheck": sorted({row["crosscheck"] for row in rows})}


def budgets(summary: dict) -> dict:
    """Each of ``BUDGETS``: at most what, what was measured, and whether it is within."""
    measured = {"run_over_baseline_deck": summary["run_over_baseline_deck"]["median"],
                "overhead_over_engine": summary["overhead_over_engine"]["median"],
                "tiny_scene_kib": summary["tiny_scene"]["disk_bytes"] / 1024}
    return {name: {"at_most": limit, "measured": measured[name], "within": measured[name] <= limit}
            for name, limit in BUDGETS.items()}


BUDGET_ROWS = {"run_over_baseline_deck": ("run / baseline deck (median)", ".3f"),
               "overhead_over_engine": ("overhead_s / engine_s (median)", ".3f"),
               "tiny_scene_kib": ("a sweep's small scene on disk, KiB (`du -sk`)", ".0f")}


def report(summary: dict) -> str:
    """README.md of the folder: what the rounds measured, nothing else."""
    med, ph = summary["median_s"], summary["phases_median_s"]
    r, d, o = (summary[k] for k in ("run_over_baseline_deck", "deck_over_baseline_deck",
                                    "overhead_over_engine"))
    lines = [
        "# A run against its deck",
        "",
        f"`{shlex.join(summary['command'])}` (the default scene), end to end in a process of its "
        f"own, against the canonical weak deck as of commit {summary['baseline_commit']} and "
        f"against the run's own deck, each run alone by the wheel's `lmp`; {summary['repeats']} "
        "rounds of the three in turn (`granchain bench --run`, `jobs/bench/end_to_end.py`). "
        f"Cross-checks: {', '.join(summary['crosscheck'])}.",
        "",
        "| ratio | median | smallest | largest |",
        "|---|---|---|---|",
        f"| run / baseline deck | {r['median']:.3f} | {r['min']:.3f} | {r['max']:.3f} |",
        f"| its deck / baseline deck | {d['median']:.3f} | {d['min']:.3f} | {d['max']:.3f} |",
        f"| overhead_s / engine_s | {o['median']:.3f} | {o['min']:.3f} | {o['max']:.3f} |",
        "",
        "Where the run's seconds go (medians over the rounds):",
        "",
        "| phase | seconds | what |",
        "|---|---|---|",
        f"| process start and end | {med['process_s']:.2f} | imports, the command line, and after "
        "`total_s` the record and publishing |",
        *(f"| {name} | {ph[name]:.2f} | {what} |" for name, what in summary["phases"].items()),
        f"| total | {med['run_s']:.2f} | the process's wall time |",
        "",
        f"Inside `engines`: LAMMPS {med['engine_s']:.2f} s, the reference {med['reference_s']:.2f} s "
        "(at the same time, in the other thread). LAMMPS alone: baseline deck "
        f"{med['baseline_deck_s']:.2f} s, the run's deck {med['deck_s']:.2f} s.",
        "",
        "`run_cost.png`: the same, drawn.",
        "",
        *_tiny_report(summary["tiny_scene"]),
        "",
        "Against the budgets (docs/speed.md: where each stands, and why):",
        "",
        "| budget | at most | measured | within |",
        "|---|---|---|---|",
        *(f"| {BUDGET_ROWS[name][0]} | {b['at_most']:g} | "
          f"{b['measured']:{BUDGET_ROWS[name][1]}} | {'yes' if b['within'] else 'no'} |"
          for name, b in summary["budgets"].items()),
    ]
    return "\n".join(lines) + "\n"


def _tiny_report(tiny: dict) -> list[str]:
    return [
        f"What a sweep keeps of a small scene: `{shlex.join(tiny['command'])}`, status "
        f"{tiny['status']}, `granchain verify`: {tiny['verify']}. Its scene folder holds "
        f"{len(tiny['files'])} files, {tiny['bytes']:,} bytes; on disk, in the file system's "
        f"blocks and with the folder's own, {tiny['disk_bytes']:,} bytes "
        f"({tiny['disk_bytes'] / 1024:.0f} KiB):",
        "",
        "| file | bytes | on disk |",
        "|---|---|---|",
        *(f"| `{f['file']}` | {f['bytes']:,} | {f['disk_bytes']:,} |" for f in tiny["files"]),
    ]


def run_cost(out: Path, repeats: int | None = None, progress=print) -> dict:
    """``end_to_end`` into ``out`` (summary.json, README.md, run_cost.png),
    published whole; a shared results folder is declared again."""
    import tempfile
    from ... import plots, record, store
    out = store.check_writable(out, replace=True)
    shared = record.is_shared(out)
    with tempfile.TemporaryDirectory(prefix="granchain-run-cost-") as tmpdir:
        summary = end_to_end(Path(tmpdir), repeats or 5, progress)
        progress("  a sweep's small scene")
        summary["tiny_scene"] = footprint(Path(tmpdir))
    summary["budgets"] = budgets(summary)
    with store.staging(out) as tmp:
        store.write_json(tmp / "summary.json", summary)
        store.write_atomic(tmp / "README.md", report(summary))
        plots.save(plots.run_cost(summary), tmp / "run_cost.png")
        store.publish(tmp, out)
    record.restate(out, shared)
    return summary
