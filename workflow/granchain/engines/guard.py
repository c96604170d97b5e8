"""Run-time guards: stop a run that blew up, name the cause, suggest a step.

A run is *stable* while

- every position and velocity is finite;
- every overlap stays inside the contact table, ``0 <= delta <= max_overlap``
  (the scene's rigorous bound on the overlaps, with its margin; LAMMPS stops by
  itself there, "Pair distance < table inner cutoff");
- the total energy (``energy``) stays within ``ENERGY_THRESHOLD`` of the
  impulse's energy ``m v_i**2 / 2`` of where it started.

A conservative scheme at a stable step keeps its energy error near
``(omega dt)**2`` of the signal's energy; past the stability limit the error
grows by a factor every step, so the threshold's exact value hardly moves the
limit (``granchain stress`` measures it). The same definition draws the
stability map and guards every run; LAMMPS's own energy record is judged by
the same threshold (``lammps.log.check_energy``).
"""

from __future__ import annotations

import numpy as np

from ..errors import StabilityError
from ..model import energy

ENERGY_THRESHOLD = 0.1    # |E - E0| / (m v_i**2 / 2) beyond this: the run is unstable
EVERY = 512               # steps between checks of a run (each check is O(N))
SUGGEST_FACTOR = 0.25     # a blown-up run is retried at a quarter of its step or less



def suggested_timestep(plan, dt: float) -> float:
    """A step to try after ``dt`` blew up: the plan's own choice when that is
    smaller, else a quarter of ``dt``."""
    return min(plan.budget.auto_timestep, SUGGEST_FACTOR * dt)


def energy_cause(error: float) -> str | None:
    """The verdict on a relative energy error ``(E - E0) / (m v_i**2 / 2)``: the
    cause of instability, or None while it is within ``ENERGY_THRESHOLD``."""
    if not np.isfinite(error):
        return "the total energy is no longer finite (NaN or inf)"
    if abs(error) > ENERGY_THRESHOLD:
        return (f"the total energy moved by {abs(error):.3g} of the impulse's energy "
                f"(threshold {ENERGY_THRESHOLD:g})")
    return None


class Guard:
    """Checks one chain in displacement form (``psi``, ``v``) against the three
    conditions; ``check`` returns the cause of instability or ``None``."""

    def __init__(self, plan, psi0, v0, engine: str = "reference", dt: float | None = None):
        self.plan, self.engine = plan, engine
        self.dt = plan.dt if dt is None else dt
        self.delta0 = plan.statics.overlaps
        self.max_overlap = plan.bounds.max_overlap
        self.scale = energy.impulse_energy(plan)
        self.e0 = float(energy.excess_energy(plan, psi0, v0))
        # what the grains from n on hold at the start, for a run that keeps them
        # there (a window): their energy and deepest overlap, summed from the end
        parts = energy.energy_parts(plan, psi0, v0)
        self._rest_energy = np.concatenate([np.cumsum(parts[::-1])[::-1], [0.0]])
        overlaps = self.delta0 + energy.overlap_changes(psi0)
        self._rest_deepest = np.concatenate([np.maximum.accumulate(overlaps[::-1])[::-1], [-np.inf]])
        self.worst = 0.0          # largest relative energy error seen
        self.last = np.nan        # (E - E0) / impulse energy at the last check, signed

    def check(self, psi, v, n: int | None = None, work: float = 0.0) -> str | None:
        """``n``: grains from n on are where they started (a window), so only
        grains and contacts before n are computed. ``work``: what the damping
        has dissipated since the start, so that ``E + work`` is what stays."""
        self.last = np.nan
        full = len(psi)
        n = full if n is None or n >= full else int(n)
        if not (np.isfinite(psi[:n]).all() and np.isfinite(v[:n]).all()):
            return "positions or velocities are no longer finite (NaN or inf)"
        if n < full:
            d = psi[:n] - psi[1:n + 1]
            deepest = max(float((self.delta0[:n] + d).max()), float(self._rest_deepest[n]))
        else:
            deepest = float((self.delta0 + energy.overlap_changes(psi)).max())
        if deepest > self.max_overlap:
            return (f"an overlap reached {deepest:.4g}, beyond the contact table's range "
                    f"(max overlap {self.max_overlap:.4g})")
        if self.scale > 0.0:
            if n < full:
                e = float(energy.energy_parts(self.plan, psi[:n + 1], v[:n + 1],
                                              contacts=n)[:n].sum()) + self._rest_energy[n]
            else:
                e = float(energy.excess_energy(self.plan, psi, v))
            self.last = (e + work - self.e0) / self.scale
            self.worst = max(self.worst, abs(self.last))
            return energy_cause(self.last)
        return None

    def enforce(self, step: int, psi, v, n: int | None = None, work: float = 0.0) -> None:
        cause = self.check(psi, v, n, work)
        if cause is not None:
            raise StabilityError(self.engine, cause, step, suggested_timestep(self.plan, self.dt))
