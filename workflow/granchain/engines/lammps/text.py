"""How numbers and file names are written into a deck.

Floats are written with 17 significant digits (``fmt``), which round-trips
every double. A file name is written as it is into the deck a run leaves
beside its outputs (it runs with ``lmp -in in.granchain`` from its folder),
and as an absolute path, quoted, into the text a session feeds to LAMMPS
(``filename``), so that LAMMPS never needs the process's working directory.
"""

from __future__ import annotations

from pathlib import Path

from ...errors import InputError

# a dump's file name with '*' or '%' is a file per step or per processor, and
# LAMMPS's quoting has no way to write a newline or three double quotes
UNWRITABLE = ("*", "%", "\n", "\r", '"""')


def fmt(x: float) -> str:
    """A float as text that reads back to the same double."""
    return repr(float(x))


def filename(name: str, folder: Path | None = None) -> str:
    """``name`` as the deck refers to it: as it is (``folder`` None), or the
    absolute path of ``folder / name``, quoted for LAMMPS (inside quotes it
    substitutes no variable and starts no comment)."""
    if folder is None:
        return name
    path = str(Path(folder).resolve() / name)
    return f'"""{path}"""' if '"' in path else f'"{path}"'


def check_folder(folder: Path, option: str = "out") -> None:
    """Refuse a folder LAMMPS cannot write its dumps into (InputError on ``option``)."""
    text = str(Path(folder).resolve())
    bad = [c for c in UNWRITABLE if c in text]
    if bad:
        raise InputError(option, text, f"LAMMPS cannot write files into a path holding {bad[0]!r} "
                                       "(a dump's name with '*' or '%' means a file per step or "
                                       "per processor); choose another folder")
