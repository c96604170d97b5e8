"""Engines behind one small interface, chosen by name.

``lammps`` runs a deck in-process through the LAMMPS Python module (the pip
wheel). The wheel's library links MPICH's ``libmpi.so.12``, which the loader
does not find on its own; :func:`load_lammps` loads it from the ``mpich``
wheel first, so importing LAMMPS just works. LAMMPS errors become
:class:`EngineError` with LAMMPS's own message; its log stays in the run folder.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from .errors import EngineError

_MPI_LIB = "libmpi.so.12"
_cwd_lock = threading.Lock()


def _mpi_candidates():
    for prefix in dict.fromkeys([sys.prefix, sys.base_prefix, sys.exec_prefix]):
        yield Path(prefix) / "lib" / _MPI_LIB
    try:
        from importlib.metadata import distribution
        for f in distribution("mpich").files or ():
            if f.name == _MPI_LIB:
                yield Path(f.locate())
    except Exception:   # no mpich distribution: the loader may still find it
        return


_lammps_module = None


def load_lammps():
    """The ``lammps`` module, with MPICH's library loaded before it."""
    global _lammps_module
    if _lammps_module is not None:
        return _lammps_module
    for path in _mpi_candidates():
        if path.exists():
            ctypes.CDLL(str(path), mode=ctypes.RTLD_GLOBAL)
            break
    try:
        import lammps
    except (ImportError, OSError) as exc:
        raise EngineError(f"cannot load the LAMMPS Python module: {exc}; "
                          "install the package with its dependencies (lammps[mpi])") from exc
    _lammps_module = lammps
    return lammps


@contextlib.contextmanager
def _inside(folder: Path):
    """Run with ``folder`` as the working directory, as the deck's file names are relative."""
    with _cwd_lock:
        before = os.getcwd()
        os.chdir(folder)
        try:
            yield
        finally:
            os.chdir(before)


def run_lammps(folder: Path, input_name: str, log_name: str = "log.lammps") -> tuple[float, str]:
    """Run ``folder/input_name`` in-process; return LAMMPS's wall time in seconds
    (instance, run and close) and its version."""
    lammps = load_lammps()
    folder = Path(folder).resolve()
    with _inside(folder):
        t0 = time.perf_counter()
        lmp = lammps.lammps(cmdargs=["-nocite", "-log", log_name, "-screen", "none"])
        try:
            lmp.file(input_name)
            version = str(lmp.version())
        except Exception as exc:   # the module raises a bare Exception with LAMMPS's text
            message = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
            raise EngineError(f"LAMMPS: {message}") from exc
        finally:
            lmp.close()
        return time.perf_counter() - t0, version


def _executable(name: str) -> Path:
    path = Path(sys.executable).parent / name
    if not path.exists():
        raise EngineError(f"cannot find {name} beside {sys.executable}; install the package "
                          "with its dependencies (lammps[mpi])")
    return path


def run_lmp(folder: Path, input_name: str, ranks: int = 1,
            log_name: str = "log.lammps") -> float:
    """Run the deck with the wheel's ``lmp`` executable, under the mpich wheel's
    ``mpiexec -n ranks`` when ranks > 1 (LAMMPS splits the chain along z into
    that many domains). Returns the wall time in seconds."""
    cmd = [str(_executable("lmp")), "-nocite", "-in", input_name, "-log", log_name,
           "-screen", "none"]
    if ranks > 1:
        cmd = [str(_executable("mpiexec")), "-n", str(int(ranks)), *cmd]
    env = dict(os.environ)
    libs = [str(p.parent) for p in _mpi_candidates() if p.exists()][:1]
    env["LD_LIBRARY_PATH"] = os.pathsep.join(filter(None, [*libs, env.get("LD_LIBRARY_PATH")]))
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        log = Path(folder) / log_name
        text = log.read_text(errors="replace") if log.exists() else res.stderr
        errors = [line for line in text.splitlines() if line.startswith("ERROR")]
        raise EngineError(f"lmp ({ranks} rank{'s' * (ranks > 1)}) failed: "
                          f"{errors[0] if errors else res.stderr.strip()[-300:]}")
    return wall
