"""Engines behind one small interface, chosen by name.

``ENGINES`` maps a name to an engine: ``lammps`` (the deck run in-process
through the LAMMPS Python module, or under MPI with ``ranks``) and the in-house
schemes ``verlet`` (velocity Verlet, step for step what LAMMPS's ``fix nve``
does), ``yoshida4`` and ``gear3`` (see ``reference``). Each engine

- ``run(plan, folder, style)`` integrates a plan and returns an
  :class:`EngineRun` (the trajectory at the plan's probes and snapshots, wall
  time, atom-steps);
- ``trials(plan, folder)`` opens a context for many runs of one chain from its
  start at steps the plan did not choose (``Trials.run(dt, steps,
  record_every)``: the cause of instability or None, the step reached, the
  largest energy error and the energy record), as the stability map needs.

``run``, ``bench`` and ``stress`` pick engines here and nowhere else.
"""

from __future__ import annotations

import dataclasses
import math
import shutil
from pathlib import Path

from . import deck, dumps, guard, lammps, reference
from .trajectory import Trajectory
from ..errors import EngineError, InputError
from ..model import energy, window as windows


@dataclasses.dataclass(frozen=True)
class EngineRun:
    """One engine's run of a plan."""

    engine: str
    trajectory: Trajectory
    wall_s: float
    atom_steps: int
    energy_error: float | None = None   # largest |E - E0| / impulse energy the guard saw
    version: str | None = None


class Lammps:
    """The LAMMPS deck, in-process (``ranks=0``) or under ``mpiexec -n ranks``."""

    name = "lammps"

    def __init__(self, ranks: int = 0):
        self.ranks = ranks

    def run(self, plan, folder, style: deck.Style = deck.TAILORED) -> EngineRun:
        """Write the deck into a fresh ``folder``, run it, read its dumps."""
        folder = Path(folder)
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
        deck.write(plan, folder, style)
        version = None
        if self.ranks:
            wall = lammps.run_lmp(folder, deck.INPUT, ranks=self.ranks)
        else:
            wall, version = lammps.run_deck(folder, deck.INPUT, deck.LOG)
        blocks = deck.deck_blocks(plan) or [(plan.steps, plan.grains)]
        return EngineRun(self.name, dumps.read_run(folder, plan), wall,
                         windows.atom_steps(blocks), version=version)

    def trials(self, plan, folder) -> "LammpsTrials":
        return LammpsTrials(plan, folder)


class LammpsTrials:
    """LAMMPS trials of one plan in one session: the deck's setup (table
    included) is read once, and each trial restores the deck's own positions
    and velocities (a LAMMPS error reopens the session)."""

    SETUP = "setup.in"

    def __init__(self, plan, folder):
        self.plan, self.folder = plan, Path(folder)
        lay = deck.layout(plan)
        deck.write(plan, self.folder, lay=lay)
        (self.folder / self.SETUP).write_text(deck.setup_text(plan, lay, windowed=False))
        self.session = self.start = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _restore(self):
        if self.session is None:
            self.session = lammps.Session(self.folder)
            self.session.file(self.SETUP)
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
            session.command(f"timestep {deck.fmt(dt)}")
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
                cause = guard.energy_cause(err)
                if cause is not None:
                    return cause, done, worst, record
        except EngineError as exc:   # LAMMPS stops by itself when an overlap leaves the table
            self.close()
            return str(exc), done, worst, record
        return None, steps, worst, record


class Reference:
    """The in-house integrator with one scheme (``reference.SCHEMES``)."""

    def __init__(self, scheme: str):
        self.name = self.scheme = scheme

    def run(self, plan, folder=None, style: deck.Style = deck.TAILORED, window=None,
            guarded: bool = True) -> EngineRun:
        """``window``: None takes the scene's, the blocks LAMMPS's deck runs
        (``deck.deck_blocks``); False or True as ``reference.run`` takes them."""
        if window is None:
            window = deck.deck_blocks(plan) or False
        res = reference.run(plan, scheme=self.scheme, window=window, guard=guarded)
        return EngineRun(self.name, res.trajectory, res.wall_s, res.atom_steps, res.energy_error)

    def trials(self, plan, folder=None) -> "ReferenceTrials":
        return ReferenceTrials(plan, self.scheme)


class ReferenceTrials:
    """Trials of one plan with one in-house scheme, each from the deck's start."""

    def __init__(self, plan, scheme: str):
        self.plan, self.scheme = plan, scheme

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        pass

    def close(self):
        pass

    def run(self, dt: float, steps: int, record_every: int):
        """The guard's checks every ``record_every`` steps and at the end."""
        state = reference.start([self.plan], self.scheme, dt)
        watch = guard.Guard(self.plan, state.psi[0], state.v[0], engine=self.scheme, dt=dt)
        record = []

        def observe(step, psi, v):
            if step % record_every == 0 or step == steps:
                cause = watch.check(psi[0], v[0])
                record.append((step, watch.last))
                if cause is not None:
                    raise _Unstable(cause, step)

        try:
            reference.integrate(state, steps, observe, range(record_every, steps + 1, record_every))
        except _Unstable as stop:
            return stop.cause, stop.step, watch.worst, record
        return None, steps, watch.worst, record


class _Unstable(Exception):
    """Ends a trial at the first failed check."""

    def __init__(self, cause: str, step: int):
        super().__init__(cause)
        self.cause, self.step = cause, step


ENGINES = {"lammps": Lammps(), **{s: Reference(s) for s in reference.SCHEMES}}
REFERENCE = "verlet"     # the scheme that checks LAMMPS: the same as fix nve


def get(name: str):
    """The engine called ``name``."""
    try:
        return ENGINES[name]
    except KeyError:
        raise InputError("engine", name, f"expected one of {', '.join(ENGINES)}") from None

