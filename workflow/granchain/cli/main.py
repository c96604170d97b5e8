"""``granchain``'s entry point: the parser from the command table, and exit statuses."""

from __future__ import annotations

import argparse
import re
import sys

from .commands import COMMANDS
from .options import SCENE_FIELDS, Parser, jobs_parent, quiet_parent, refusal, scene_parent
from ..errors import InputError, interrupted


class _Version(argparse.Action):
    """``--version``: ``record.about()``, asked only when the option is given
    (it asks git for the commit and imports the lammps module)."""

    def __call__(self, parser, namespace, values, option_string=None):
        from ..record import about
        print(about())
        parser.exit()


def as_given(args, exc: InputError) -> InputError:
    """A refusal naming a scene's field as the user gave it: a scene file's field
    as the file names it (``inputs.files.as_field``: ``chain.toml: gravity``), a
    drive of the options by its option (``--drive-amplitude``), the beads of
    ``--material`` by its options (``--diameter``, ``--grains``, ``--material``, ``--floor``);
    other refusals as they are."""
    option = exc.option
    if option not in SCENE_FIELDS | {"repeat"} \
            and not re.match(r"(grains\[\d+\]|striker|floor|drive)\.", option):
        return exc
    if option.startswith("drive.") and getattr(args, "drive_kind", None) is not None:
        name = {"duration": "sweep", "material": "face", "rigid": "face", "kind": ""}.get(
            option[6:], option[6:])
        return InputError(f"drive_{name}".rstrip("_"), exc.value, exc.allowed)
    if getattr(args, "scene", None) is not None:
        from ..inputs import files
        given = {k for k, v in vars(args).items() if k in SCENE_FIELDS and v is not None}
        given |= {k for k, flag in (("compact_deck", "literal_deck"), ("window", "no_window"),
                                    ("forces", "no_forces")) if getattr(args, flag, False)}
        return files.as_field(args.scene, exc, given)
    where, _, field = option.partition(".")
    if where == "floor":
        return InputError("floor", exc.value, exc.allowed)
    if where == "grains[1]":
        option = {"diameter": "diameter", "count": "grains"}.get(field, "material")
        return InputError(option, exc.value, exc.allowed)
    return exc


def build_parser() -> argparse.ArgumentParser:
    parents = {"scene": scene_parent(axes=False), "axes": scene_parent(axes=True),
               "quiet": quiet_parent(), "jobs": jobs_parent()}
    parser = Parser(prog="granchain", description="Waves in granular chains in LAMMPS, "
                     "cross-checked against an in-house integrator (Phys. Rev. E 63, 061310).")
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="print granchain's version and commit, those of LAMMPS, Python, "
                             "NumPy and MDAnalysis, and what to cite; then exit")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    for name, cmd in COMMANDS.items():
        p = sub.add_parser(name, help=cmd.help, description=cmd.description,
                           parents=[parents[k] for k in cmd.parents])
        cmd.options(p)
    return parser


def main(argv=None) -> int:
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if args.command is None:
            parser.print_help()
            return 2
        cmd = COMMANDS[args.command]
        try:      # checks in prepare, and any an input meets only once the work reads it
            return cmd.run(args, cmd.prepare(args))
        except InputError as exc:
            print(refusal(as_given(args, exc)), file=sys.stderr)
            return 2
    except KeyboardInterrupt:
        return _interrupted()
    except Exception as exc:
        if interrupted(exc):
            return _interrupted()
        if not isinstance(exc, OSError):
            raise
        from .. import store   # a full disk, a read-only folder, no locks: the path and why
        print(f"granchain: {store.failure(exc)}", file=sys.stderr)
        return 1


def _interrupted() -> int:
    print("granchain: interrupted; earlier results are untouched", file=sys.stderr)
    return 130


def entry() -> None:
    """The console script and ``python -m granchain``: ``main``, then the
    process ends once its output is flushed and its ``atexit`` handlers have
    run, without tearing down every module one object at a time (numba's,
    matplotlib's, LAMMPS's: about 0.4 s of a run). Only for a process that
    is the command; ``main`` itself returns."""
    import atexit
    import os
    try:
        code = main()
    except SystemExit as exc:          # argparse's --help and its refusals
        code = exc.code
        if code is not None and not isinstance(code, int):
            print(code, file=sys.stderr)
            code = 1
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe: nothing more to say
            pass
    os._exit(code or 0)


if __name__ == "__main__":
    entry()
