"""Engines by name: the one place an engine is picked.

``ENGINES`` maps a name to an engine (``base``): ``lammps`` (the deck run
in-process through the LAMMPS Python module, or under MPI with ``ranks``) and
the in-house schemes ``verlet`` (velocity Verlet, step for step what LAMMPS's
``fix nve`` does), ``yoshida4`` and ``gear3`` (``reference.spec``). The
reference that checks LAMMPS is ``REFERENCE``. Every job asks ``get`` for its
engines; ``lammps(ranks)`` is LAMMPS under ``mpiexec -n ranks``.
"""

from __future__ import annotations

from .lammps.engine import Lammps
from .reference.engine import Reference
from .reference.spec import SCHEMES
from ..errors import InputError

ENGINES = {"lammps": Lammps(), **{s: Reference(s) for s in SCHEMES}}
REFERENCE = "verlet"     # the scheme that checks LAMMPS: the same as fix nve


def get(name: str):
    """The engine called ``name``."""
    try:
        return ENGINES[name]
    except KeyError:
        raise InputError("engine", name, f"expected one of {', '.join(ENGINES)}") from None


def lammps(ranks: int = 0) -> Lammps:
    """LAMMPS in-process (``ranks`` 0) or under ``mpiexec -n ranks`` (the lmp executable)."""
    return ENGINES["lammps"] if not ranks else Lammps(ranks)


def reference() -> Reference:
    """The reference that checks LAMMPS (``REFERENCE``)."""
    return ENGINES[REFERENCE]
