"""MPICH, as the LAMMPS wheel links it: found, loaded and initialised once per process.

The wheel's library links ``libmpi.so.12``, which the loader does not find on
its own; ``load`` loads it from the ``mpich`` wheel first (``RTLD_GLOBAL``), so
that importing LAMMPS just works. ``init`` initialises MPI at
``MPI_THREAD_SERIALIZED``: at that level the MPI standard allows calls from any
thread of the process, provided no two overlap. granchain opens one LAMMPS
instance at a time (``session.Session`` holds a process-wide lock for its
whole life), creates and closes it in the calling thread and runs its commands
in one worker thread while the caller waits, so no two MPI calls ever overlap
whichever thread initialised MPI. LAMMPS itself would call ``MPI_Init`` (level
single) from whichever thread first opened it, a level that allows MPI calls
from that thread only.
"""

from __future__ import annotations

import ctypes
import sys
import threading
from pathlib import Path

from ...errors import EngineError

LIBRARY = "libmpi.so.12"
THREAD_SERIALIZED = 2        # MPI_THREAD_SERIALIZED in MPICH's mpi.h (single 0, funneled 1, multiple 3)
_lock = threading.Lock()
_lib = None
level: int | None = None     # the thread level MPI provides, once initialised


def candidates():
    """Where the mpich wheel may have put its library."""
    for prefix in dict.fromkeys([sys.prefix, sys.base_prefix, sys.exec_prefix]):
        yield Path(prefix) / "lib" / LIBRARY
    try:
        from importlib.metadata import distribution
        for f in distribution("mpich").files or ():
            if f.name == LIBRARY:
                yield Path(f.locate())
    except Exception:   # no mpich distribution: the loader may still find it
        return


def library() -> Path | None:
    """The first candidate that exists, or None (the loader may still find one)."""
    return next((p for p in candidates() if p.exists()), None)


def load():
    """MPICH's library, loaded globally so that LAMMPS's links resolve (None if
    it is not found here: the system's loader may have its own)."""
    global _lib
    with _lock:
        if _lib is None:
            path = library()
            _lib = ctypes.CDLL(str(path) if path else LIBRARY, mode=ctypes.RTLD_GLOBAL)
        return _lib


def init() -> int:
    """Initialise MPI at ``THREAD_SERIALIZED`` unless it is already (by an
    earlier call, or by another library such as mpi4py); return the level it
    provides. Refuses (EngineError) a level below serialized, under which
    LAMMPS's worker thread may not call MPI."""
    global level
    lib = load()
    with _lock:
        if level is None:
            flag = ctypes.c_int(0)
            lib.MPI_Initialized(ctypes.byref(flag))
            provided = ctypes.c_int(-1)
            if flag.value:
                lib.MPI_Query_thread(ctypes.byref(provided))
            elif lib.MPI_Init_thread(None, None, ctypes.c_int(THREAD_SERIALIZED),
                                     ctypes.byref(provided)) != 0:
                raise EngineError("MPI_Init_thread failed: MPI cannot be initialised for LAMMPS")
            level = provided.value
        if level < THREAD_SERIALIZED:
            raise EngineError(f"MPI was initialised at thread level {level}, below "
                              f"MPI_THREAD_SERIALIZED ({THREAD_SERIALIZED}): granchain runs "
                              "LAMMPS in a worker thread; initialise MPI at that level or above")
        return level
