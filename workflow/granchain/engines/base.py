"""What every engine offers, and what one run of it returns.

An engine (``registry.ENGINES``, picked by name there and nowhere else) has a
``name`` and

- ``run(plan, folder, style)``: integrate the plan and return an
  :class:`EngineRun` (the trajectory at the plan's probes and snapshots, its
  wall time and atom-steps);
- ``trials(plan, folder)``: a context for many runs of one chain from its
  start, at steps the plan did not choose (``Trials.run(dt, steps,
  record_every)`` returns the cause of instability or None, the step reached,
  the largest energy error and the energy record), as the stability map needs.

Each kind adds what only it can do: LAMMPS ``start`` (the deck running in its
worker thread while the caller works), the reference ``run`` with its own
window, kernels and guard, and ``run_batch``.
"""

from __future__ import annotations

import dataclasses

from .trajectory import Trajectory


@dataclasses.dataclass(frozen=True)
class EngineRun:
    """One engine's run of a plan."""

    engine: str
    trajectory: Trajectory
    wall_s: float
    atom_steps: int
    energy_error: float | None = None   # largest |E - E0| / impulse energy the guard saw
    version: str | None = None
    energy_rows: list | None = None     # a dissipative run's energies at the snapshots
