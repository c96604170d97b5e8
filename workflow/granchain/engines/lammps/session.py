"""LAMMPS in-process through its Python module (the pip wheel): the one way
granchain opens it.

A ``Session`` is one LAMMPS instance. Its log is an absolute path, and the
commands it is given name their files by absolute path (``deck.script``), so
LAMMPS never depends on, nor changes, the process's working directory. It is
opened and closed in the calling thread, and ``start`` runs a deck in one
worker thread while the caller does other work (the reference, reading
dumps), as one call into LAMMPS (``commands_string``): the worker never waits
for Python's lock between two commands while the caller's thread holds it
(line by line, the deck's 1,300 commands took the default run from 11 to 25 s
beside a busy caller). ``stop`` ends the run at its next step
(``lammps_force_timeout``), after which LAMMPS skips every ``run`` left, so an
interrupted run never leaves LAMMPS running.
One session exists at a time in a process (a lock held from open to close),
which is what MPI at the thread level granchain asks for requires (``mpi``).
LAMMPS's errors become :class:`EngineError` with its own message.

Opening the first session loads what LAMMPS needs process-wide before any
worker thread exists: MPICH, MPI itself, and the ``lammps`` package (with the
environment kept, ``imports``).
"""

from __future__ import annotations

import threading
from pathlib import Path

from . import imports, mpi
from ...errors import EngineError, interrupted

_module = None
_one_at_a_time = threading.Lock()
JOIN_S = 0.05                    # the caller's wait between looks at the worker


def load_lammps():
    """The ``lammps`` module, MPICH loaded and MPI initialised before it."""
    global _module
    if _module is not None:
        return _module
    try:
        mpi.init()
    except OSError as exc:
        raise EngineError(f"cannot load MPICH's {mpi.LIBRARY}: {exc}; install the package with "
                          "its dependencies (lammps[mpi])") from exc
    try:
        _module = imports.quietly("lammps")
    except (ImportError, OSError) as exc:
        if interrupted(exc):
            raise KeyboardInterrupt from exc
        raise EngineError(f"cannot load the LAMMPS Python module: {exc}; "
                          "install the package with its dependencies (lammps[mpi])") from exc
    return _module


def _message(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else repr(exc)


class Session:
    """One LAMMPS instance (see the module), writing its log to ``log`` (an
    absolute path; None: no log). Use as a context manager: it is always
    closed, its run stopped first."""

    def __init__(self, log: Path | None = None):
        module = load_lammps()
        _one_at_a_time.acquire()
        self.lmp = None
        try:
            self.lmp = module.lammps(cmdargs=["-nocite", "-log",
                                              "none" if log is None else str(Path(log).resolve()),
                                              "-screen", "none"])
        except BaseException as exc:      # a Ctrl-C too: the next session must open
            _one_at_a_time.release()
            if not isinstance(exc, Exception):
                raise
            if interrupted(exc):
                raise KeyboardInterrupt from exc
            raise EngineError(f"LAMMPS: {_message(exc)}") from exc
        self._stop = threading.Event()
        self._done = threading.Event()              # set by the worker as it ends
        self._thread: threading.Thread | None = None
        self.error: BaseException | None = None     # what stopped the worker's commands

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- commands, in the calling thread or the worker's ------------------------

    def command(self, text: str) -> None:
        """One command (a line)."""
        self._call(self.lmp.command, text)

    @staticmethod
    def _call(fn, text: str) -> None:
        try:
            fn(text)
        except Exception as exc:   # the module raises a bare Exception with LAMMPS's text
            if interrupted(exc):
                raise KeyboardInterrupt from exc
            raise EngineError(f"LAMMPS: {_message(exc)}") from exc

    def commands(self, lines) -> bool:
        """Each line in turn (comments and blanks as LAMMPS takes them); False
        if ``stop`` came first."""
        for line in lines:
            if self._stop.is_set():
                return False
            self.command(line)
        return True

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

    # -- the worker -------------------------------------------------------------
    # Whether the worker runs is the event it sets as it ends, not
    # ``Thread.is_alive``: Python 3.11's ``Thread.join(timeout)`` interrupted by
    # KeyboardInterrupt can take the live thread for stopped (its bpo-45274
    # handler releases the running thread's lock), and LAMMPS would then be
    # closed under its run.

    def start(self, lines) -> None:
        """Run ``lines`` in the worker thread, as one call (see the module);
        ``error`` then holds what stopped them, if anything did."""
        text = "\n".join(lines)

        def work():
            try:
                if not self._stop.is_set():
                    self._call(self.lmp.commands_string, text)
            except BaseException as exc:    # judged by the caller, in its own thread
                self.error = exc
            finally:
                self._done.set()

        self._done.clear()
        self._thread = threading.Thread(target=work, name="lammps", daemon=True)
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread is not None and not self._done.is_set()

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the worker (at most ``timeout``); whether it has finished."""
        if self._thread is not None:
            self._done.wait(timeout)
        return not self.running

    def stop(self) -> None:
        """End the worker's run at its next step (LAMMPS skips the runs left),
        then wait for it; an interrupt while waiting is raised once it has ended."""
        interrupted = None
        if self.running:
            self._stop.set()
            self.lmp.force_timeout()
        while self.running:
            try:
                self._done.wait(JOIN_S)
            except KeyboardInterrupt as exc:      # the run ends within a step: wait for it
                interrupted = exc
        if self._thread is not None:
            self._thread.join()                   # LAMMPS is done: only its return is left
        if interrupted is not None:
            raise interrupted

    def close(self) -> None:
        """Stop the worker if it runs, close LAMMPS, let the next session open."""
        if self.lmp is None:
            return
        try:
            self.stop()
        finally:
            lmp, self.lmp = self.lmp, None
            try:
                lmp.close()
            finally:
                _one_at_a_time.release()
