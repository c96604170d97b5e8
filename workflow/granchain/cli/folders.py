"""``granchain verify`` and ``share``: stored folders checked against their
manifests and shared statements (``verify``), and results folders declared shared."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import InputError


def verify_options(p):
    p.add_argument("dir", metavar="DIR", help="a run folder, a sweep (or reproduce) folder, a "
                                              "shared folder, or a folder of them (results)")


def verify_prepare(args):
    from .. import verify
    return Path(args.dir), verify.kind(args.dir)     # refused here if it is none of these


def _verify_line(folder, report) -> str:
    """The summary of one folder: intact or how many findings, in how many run
    folders, and for a shared folder what it keeps and leaves out."""
    n, runs = len(report.found), f"{report.runs} run folder{'s' * (report.runs != 1)}"
    shared = None if report.kept is None else (
        f"shared: {report.kept} file{'s' * (report.kept != 1)} kept; "
        + (f"left out: {', '.join(report.left_out)}" if report.left_out else "nothing left out"))
    if n:
        return f"{folder}: {n} finding{'s' * (n != 1)} in {runs}" + (f" ({shared})" * bool(shared))
    if shared is None:
        return f"{folder}: intact ({runs} checked)"
    return f"{folder}: intact ({f'{runs} checked; ' if report.runs else ''}{shared})"


def verify_run(args, context) -> int:
    from .. import verify
    folder, kind = context
    reports = verify.check_all(folder) if kind == "results" else [(folder, verify.check(folder))]
    for place, report in reports:
        for line in report.found:
            print(place / line)
        if kind == "results":
            print(_verify_line(place, report), file=sys.stderr)
    if kind != "results":
        print(_verify_line(folder, reports[0][1]), file=sys.stderr)
        return 1 if reports[0][1].found else 0
    bad = sum(bool(r.found) for _, r in reports)
    total = sum(len(r.found) for _, r in reports)
    folders = f"{len(reports)} result folder{'s' * (len(reports) != 1)}"
    print(f"{folder}: {folders}, {'all ' * (len(reports) != 1)}intact" if not bad else
          f"{folder}: {total} finding{'s' * (total != 1)} in {bad} of {len(reports)} folders",
          file=sys.stderr)
    return 1 if bad else 0


def share_options(p):
    p.add_argument("dir", metavar="DIR", help="the results folder to share (a run, sweep, study, "
                                              "benchmark folder)")


def share_prepare(args):
    folder = Path(args.dir)
    if not folder.is_dir():
        raise InputError("DIR", args.dir, "expected a folder, and this is a file"
                         if folder.exists() else "no such folder")
    return folder


def share_run(args, folder) -> int:
    from .. import store, verify
    doc = verify.share(folder)
    st, _ = store.shared.parse(doc)
    left = store.shared.tally(store.shared.survey(folder, st.rules_in).left_out)
    total = sum(e["size"] for e in doc["kept"].values())
    size = f"{total / 1e6:.1f} MB" if total >= 1e5 else f"{total / 1e3:.1f} kB"
    rules = ", ".join(e["pattern"] for e in doc["left_out"])
    print(f"{folder / store.SHARED}: {len(doc['kept'])} files kept ({size}); "
          + (f"left out: {rules}" + (f" ({', '.join(left)} here)" if left else "")
             if rules else "nothing left out"))
    return 0
