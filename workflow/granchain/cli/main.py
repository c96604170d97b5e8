"""``granchain``'s entry point: the parser from the command table, and exit statuses."""

from __future__ import annotations

import argparse
import sys

from .commands import COMMANDS
from .options import Parser, jobs_parent, quiet_parent, refusal, scene_parent
from ..errors import InputError


class _Version(argparse.Action):
    """``--version``: ``record.about()``, asked only when the option is given
    (it asks git for the commit and imports the lammps module)."""

    def __call__(self, parser, namespace, values, option_string=None):
        from ..record import about
        print(about())
        parser.exit()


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
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    cmd = COMMANDS[args.command]
    try:
        try:
            context = cmd.prepare(args)
        except InputError as exc:
            print(refusal(exc), file=sys.stderr)
            return 2
        return cmd.run(args, context)
    except KeyboardInterrupt:
        print("granchain: interrupted; earlier results are untouched", file=sys.stderr)
        return 130
    except OSError as exc:     # a full disk, a read-only folder, no locks: the path and why
        from .. import store
        print(f"granchain: {store.failure(exc)}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
