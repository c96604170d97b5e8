"""The LAMMPS engine: a plan's deck run in-process (or under MPI), read back.

``Lammps.start(plan, folder)`` opens a session in the calling thread and runs
the deck already written in ``folder`` in LAMMPS's worker thread; the
``Running`` it returns reads each finished segment's dumps while the caller
waits (``wait``), and stops LAMMPS before anything else happens to the folder
when the caller leaves its ``with`` block by an exception (an interrupt
included). ``run`` writes a fresh deck and runs it to the end;
``trials`` runs one chain from its start at steps of the caller's choosing.
"""

from __future__ import annotations

import math
import shutil
import time
from pathlib import Path

from . import deck, dumps, executable, log
from .names import INPUT, LOG
from .script import setup_text
from .session import JOIN_S, Session
from .style import TAILORED, Style
from .text import fmt
from ..base import EngineRun
from ..guard import energy_cause
from ...errors import EngineError
from ...model import energy, window as windows
from ...model.layout import Layout, layout


class Running:
    """LAMMPS running ``plan``'s deck in ``folder`` (see the module)."""

    def __init__(self, plan, folder: Path, lay: Layout | None = None, style: Style = TAILORED):
        self.plan, self.folder = plan, Path(folder).resolve()
        lay = layout(plan) if lay is None else lay
        self.table_length = lay.table_length
        lines = deck.script(plan, self.folder, style, lay).splitlines()
        self.reader = dumps.SegmentReader(plan, self.folder)
        self.failure: EngineError | None = None
        self._t0, self.wall_s = time.perf_counter(), None
        self.session = Session(log=self.folder / LOG)
        try:
            self.version = self.session.version()
            self.session.start(lines)
        except BaseException:     # no caller's ``with`` holds it yet
            self.close()
            raise

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self) -> None:
        """Stop LAMMPS if it still runs, and close it."""
        if self.session is not None:
            session, self.session = self.session, None
            try:
                session.close()
            finally:
                if self.wall_s is None:
                    self.wall_s = time.perf_counter() - self._t0

    def wait(self, read: bool = True, meanwhile=None) -> None:
        """Until LAMMPS has finished, reading (``read``) each segment it has
        completed, and calling ``meanwhile()`` once while LAMMPS still runs (not
        at all if it ends within the first ``JOIN_S``; what fails there is the
        caller's next work's, and left to it); then LAMMPS's own error (a
        blow-up as StabilityError), or else the first dump that did not read,
        is raised."""
        session = self.session
        while not session.join(JOIN_S):
            if meanwhile is not None:
                work, meanwhile = meanwhile, None
                try:
                    work()
                except Exception:      # the next scene meets it again, and reports it
                    pass
            if read and self.failure is None:
                try:
                    self.reader.poll()
                except EngineError as exc:   # judged once LAMMPS has stopped
                    self.failure = exc
        error = session.error
        self.close()
        if isinstance(error, EngineError):
            raise log.failure(self.plan, self.folder, error)
        if error is not None:
            raise error
        if self.failure is not None:
            raise self.failure

    def energy(self, reference_error: float | None = None) -> dict:
        """The run's energy record, judged (``log.check_energy``; StabilityError
        past the threshold); the granular deck tallies no contact energy."""
        if self.plan.drive is not None:
            return {"status": "not judged", "max_rel_error": None,
                    "reason": "a drive does work on the chain: its energy is not conserved"}
        if self.plan.damping is not None:
            return log.check_kinetic(self.plan, *log.read_kinetic(self.folder / LOG),
                                     si=self.plan.scene.chain is not None)
        if self.plan.pair == "granular":
            return {"status": "not recorded", "max_rel_error": None,
                    "reason": "pair granular tallies no contact energy"}
        return log.check_energy(self.plan, self.table_length, *log.read_log(self.folder / LOG),
                                reference_error=reference_error)

    def trajectory(self):
        """The probes and snapshots of every segment (the rest read now)."""
        return self.reader.finish()


class Lammps:
    """The LAMMPS deck, in-process (``ranks=0``) or under ``mpiexec -n ranks``."""

    name = "lammps"

    def __init__(self, ranks: int = 0):
        self.ranks = ranks

    def warm_up(self) -> None:
        """Load MPICH and LAMMPS (one instance, closed) now, as a process's first
        run would (a sweep's workers, before their first scene)."""
        Session(None).close()

    def start(self, plan, folder, lay: Layout | None = None, style: Style = TAILORED) -> Running:
        """LAMMPS running the deck already written in ``folder`` (in-process)."""
        return Running(plan, folder, lay, style)

    def run_written(self, folder, log_name: str = "log.lammps") -> float:
        """The deck already in ``folder`` run by the wheel's ``lmp`` alone, in a
        process of its own (under ``mpiexec`` for ranks > 1); its wall time."""
        return executable.run_lmp(Path(folder), INPUT, ranks=max(self.ranks, 1),
                                  log_name=log_name)

    def run(self, plan, folder, style: Style = TAILORED) -> EngineRun:
        """Write the deck into a fresh ``folder``, run it, read its dumps."""
        folder = Path(folder)
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        deck.write(plan, folder, style)
        version = None
        if self.ranks:
            wall = executable.run_lmp(folder, INPUT, ranks=self.ranks)
            trajectory = dumps.read_run(folder, plan)
        else:
            with self.start(plan, folder, style=style) as running:
                running.wait()
                trajectory = running.trajectory()
            wall, version = running.wall_s, running.version
        blocks = windows.engine_blocks(plan) or [(plan.steps, plan.grains)]
        return EngineRun(self.name, trajectory, wall, windows.atom_steps(blocks), version=version)

    def trials(self, plan, folder) -> "LammpsTrials":
        return LammpsTrials(plan, folder)


class LammpsTrials:
    """LAMMPS trials of one plan in one session: the deck's setup (table
    included) is read once, and each trial restores the deck's own positions
    and velocities (a LAMMPS error reopens the session)."""

    def __init__(self, plan, folder):
        self.plan, self.folder = plan, Path(folder).resolve()
        lay = layout(plan)
        deck.write(plan, self.folder, lay=lay)
        self.setup = setup_text(plan, lay, windowed=False, folder=self.folder).splitlines()
        self.session = self.start = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _restore(self):
        if self.session is None:
            self.session = Session()
            self.session.commands(self.setup)
            if self.start is None:
                self.start = (self.session.gather("x"), self.session.gather("v"))
                return
        self.session.scatter("x", self.start[0])
        self.session.scatter("v", self.start[1])

    def close(self):
        if self.session is not None:
            self.session.close()
            self.session = None

    def run(self, dt: float, steps: int, record_every: int):
        """Energies from LAMMPS's own computes, relative to the impulse's energy,
        every ``record_every`` steps and at the end."""
        self._restore()
        session = self.session
        scale = energy.impulse_energy(self.plan)
        record, worst, done = [], 0.0, 0
        try:
            session.command("reset_timestep 0")
            session.command(f"timestep {fmt(dt)}")
            session.command(f"thermo {record_every}")
            session.command("run 0 post no")       # neighbours from the restored positions; E(0)
            fixes = ("gravity", "press") if self.plan.statics.precompression > 0 else ("gravity",)
            e0 = session.energy(fixes)
            while done < steps:
                chunk = min(record_every, steps - done)
                session.command(f"run {chunk} pre no post no")
                done += chunk
                err = (session.energy(fixes) - e0) / scale
                record.append((done, err))
                if math.isfinite(err):
                    worst = max(worst, abs(err))
                cause = energy_cause(err)
                if cause is not None:
                    return cause, done, worst, record
        except EngineError as exc:   # LAMMPS stops by itself when an overlap leaves the table
            self.close()
            return str(exc), done, worst, record
        return None, steps, worst, record
