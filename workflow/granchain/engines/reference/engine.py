"""The reference as an engine: one scheme's runs of a plan, and its trials."""

from __future__ import annotations

from . import driver, kernels
from ..base import EngineRun
from ..guard import Guard
from ...model import window as windows


class Reference:
    """The in-house integrator with one scheme (``spec.SCHEMES``)."""

    def __init__(self, scheme: str):
        self.name = self.scheme = scheme

    def warm_up(self, plan=None) -> float:
        """Compile the kernel of the scheme (and of ``plan``'s damping) or load it
        from numba's cache now; the seconds it took (0 once done). A run calls it before LAMMPS's worker thread starts:
        compiling switches the C library's locale (llvmlite's module printer sets
        LC_ALL to C and back), which no other thread may see mid-way."""
        return kernels.warm_up(self.scheme, plan is not None and plan.damping is not None)

    def run(self, plan, folder=None, style=None, window=None, guarded: bool = True,
            kernel: str | None = None) -> EngineRun:
        """``window``: None takes the scene's, the blocks LAMMPS's deck runs
        (``model.window.engine_blocks``); False or True as ``driver.run`` takes
        them. ``kernel``: ``driver.KERNELS`` (None: compiled where numba is).
        ``folder`` and ``style`` are LAMMPS's and ignored."""
        if window is None:
            window = windows.engine_blocks(plan) or False
        res = driver.run(plan, scheme=self.scheme, window=window, guard=guarded, kernel=kernel)
        return EngineRun(self.name, res.trajectory, res.wall_s, res.atom_steps, res.energy_error,
                         energy_rows=res.energy_rows)

    def run_batch(self, plans, window=False, guarded: bool = True) -> list[EngineRun]:
        """Scenes of one chain and step as rows of one array (``driver.run_batch``)."""
        return [EngineRun(self.name, r.trajectory, r.wall_s, r.atom_steps, r.energy_error)
                for r in driver.run_batch(plans, scheme=self.scheme, window=window,
                                          guard=guarded)]

    def state(self, plan, kernel: str | None = None) -> driver.State:
        """The plan's start, ready to ``advance`` (the bare kernel, as the
        benchmark times it)."""
        return driver.start([plan], self.scheme, plan.dt, kernel)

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
        state = driver.start([self.plan], self.scheme, dt)
        watch = Guard(self.plan, state.psi[0], state.v[0], engine=self.scheme, dt=dt)
        record = []

        def observe(step, psi, v):
            if step % record_every == 0 or step == steps:
                cause = watch.check(psi[0], v[0])
                record.append((step, watch.last))
                if cause is not None:
                    raise _Unstable(cause, step)

        try:
            driver.integrate(state, steps, observe, range(record_every, steps + 1, record_every))
        except _Unstable as stop:
            return stop.cause, stop.step, watch.worst, record
        return None, steps, watch.worst, record


class _Unstable(Exception):
    """Ends a trial at the first failed check."""

    def __init__(self, cause: str, step: int):
        super().__init__(cause)
        self.cause, self.step = cause, step
