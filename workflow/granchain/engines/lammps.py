"""LAMMPS, in-process through its Python module (the pip wheel), or as the
wheel's ``lmp`` executable under MPI.

The wheel's library links MPICH's ``libmpi.so.12``, which the loader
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

import numpy as np

from ..errors import EngineError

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
    """Run with ``folder`` as the working directory, as the deck's file names are
    relative (the working directory is the process's: one LAMMPS call at a time)."""
    with _cwd_lock:
        before = os.getcwd()
        os.chdir(folder)
        try:
            yield
        finally:
            os.chdir(before)


def _message(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else repr(exc)


class Session:
    """One LAMMPS instance working in ``folder``: the only way granchain opens
    LAMMPS. Commands and files run with ``folder`` as the working directory;
    LAMMPS's errors become :class:`EngineError` with its own message. Use as a
    context manager (the instance is always closed)."""

    def __init__(self, folder, log: str = "none"):
        self.folder = Path(folder).resolve()
        lammps = load_lammps()
        with _inside(self.folder):
            self.lmp = lammps.lammps(cmdargs=["-nocite", "-log", log, "-screen", "none"])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        if self.lmp is not None:
            self.lmp.close()
            self.lmp = None

    def _do(self, fn, *args):
        with _inside(self.folder):
            try:
                return fn(*args)
            except Exception as exc:   # the module raises a bare Exception with LAMMPS's text
                raise EngineError(f"LAMMPS: {_message(exc)}") from exc

    def file(self, name: str) -> None:
        self._do(self.lmp.file, name)

    def command(self, text: str) -> None:
        self._do(self.lmp.command, text)

    def version(self) -> str:
        return str(self.lmp.version())

    def gather(self, name: str):
        """Per-atom vector ``name`` (``x`` or ``v``) of every atom, in id order."""
        return self.lmp.gather_atoms(name, 1, 3)

    def scatter(self, name: str, values) -> None:
        self.lmp.scatter_atoms(name, 1, 3, values)

    def energy(self, fixes=("gravity",), ke: str = "ke", pe: str = "pe") -> float:
        """Total energy now: ``compute ke`` + ``compute pe pair`` + the scalars of
        the external fields ``fixes`` (their ids as the deck names them; energy
        must have been tallied on this step, which a thermo output on it does)."""
        from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR
        lmp = self.lmp
        k = lmp.extract_compute(ke, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
        u = lmp.extract_compute(pe, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
        g = sum(float(lmp.extract_fix(f, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)) for f in fixes)
        return float(k) + float(u) + g


def run_deck(folder: Path, input_name: str, log_name: str = "log.lammps") -> tuple[float, str]:
    """Run ``folder/input_name`` in-process; return LAMMPS's wall time in seconds
    (instance, run and close) and its version."""
    t0 = time.perf_counter()
    with Session(folder, log=log_name) as session:
        session.file(input_name)
        version = session.version()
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


# LAMMPS sums absolute energies: differences below this fraction of their
# magnitude (|ke| + |pe| + |gravity's|) are rounding, not dynamics (16 ulps;
# measured: 2.4 ulps on the default 3000-grain chain)
ROUNDING = 16 * float(np.finfo(float).eps)
# thermo columns, as LAMMPS heads them: kinetic, pair, and the energy of every
# external field (gravity's, and a precompression's where there is one)
ENERGY_COLUMNS = ("Step", "c_ke", "c_pe", "f_gravity")


def _energy_header(words) -> bool:
    return (tuple(words[:4]) == ENERGY_COLUMNS
            and all(w.startswith("f_") for w in words[4:]))


def read_log(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps, total energies and their magnitudes (``|ke| + |pe| + |fields'|``)
    from the thermo blocks of a LAMMPS log written by a granchain deck (columns
    ``ENERGY_COLUMNS`` and any further ``f_`` fields). A step printed twice (the
    end of one run, the start of the next) is kept once: both rows hold the same
    state, so what differs between them is what the new run tallies (a window
    that grew brings pairs of resting grains back into the pair energy), and
    the totals after it are taken relative to that start."""
    steps, totals, sizes = [], [], []
    offset = 0.0
    width = None
    with open(path, errors="replace") as fh:
        for line in fh:
            words = line.split()
            if _energy_header(words):
                width = len(words) - 1
                continue
            if width is not None:
                try:
                    step, *values = (float(w) for w in words)
                except ValueError:
                    width = None
                    continue
                if len(values) != width:
                    width = None
                    continue
                total = sum(values)
                if steps and int(step) == steps[-1]:
                    offset += totals[-1] - (total + offset)
                    continue
                steps.append(int(step))
                totals.append(total + offset)
                sizes.append(sum(abs(x) for x in values))
    return (np.array(steps, dtype=np.int64), np.array(totals, dtype=float),
            np.array(sizes, dtype=float))
