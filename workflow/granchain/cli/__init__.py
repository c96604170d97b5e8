"""The ``granchain`` command: a command table over the library.

Each subcommand is a row of ``commands.COMMANDS``: its options (shared ones
come from the parent parsers of ``options``) and a handler that calls the
library. The library names fields and parameters (``v_impulse``, ``out``);
``options.flag`` maps them to options (``--v-impulse``, ``--out``) there and
nowhere else. Errors go to stderr as one line, ``granchain: <option>: <what
is wrong>``; bad input exits with status 2 before anything runs or is
written, a failed run (LAMMPS error, instability, cross-check beyond
tolerance) or a folder that cannot be written (a full disk, a read-only file
system: the path and the cause) with status 1, an interrupted one with 130.

By part: ``options`` (the parsers, and options made library values),
``commands`` (the command table), ``main`` (the parser and the entry point).
"""

from .main import main
from .options import flag

__all__ = ["main", "flag"]
