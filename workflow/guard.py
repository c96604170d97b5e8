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
stability map and guards every run.
"""

from __future__ import annotations

import numpy as np

from . import energy
from .errors import EngineError, StabilityError

ENERGY_THRESHOLD = 0.1    # |E - E0| / (m v_i**2 / 2) beyond this: the run is unstable
EVERY = 512               # steps between checks of a run (each check is O(N))
SUGGEST_FACTOR = 0.25     # a blown-up run is retried at a quarter of its step or less
# LAMMPS's own errors that mean the dynamics blew up
LAMMPS_BLOWUPS = ("Pair distance < table inner cutoff", "Out of range atoms", "Lost atoms",
                  "Non-numeric atom coords", "Bond atoms missing")


def suggested_timestep(scene, dt: float) -> float:
    """A step to try after ``dt`` blew up: the scene's own choice when that is
    smaller, else a quarter of ``dt``."""
    return min(scene.auto_timestep, SUGGEST_FACTOR * dt)


class Guard:
    """Checks one chain in displacement form (``psi``, ``v``) against the three
    conditions; ``check`` returns the cause of instability or ``None``."""

    def __init__(self, scene, psi0, v0, engine: str = "reference", dt: float | None = None):
        self.scene, self.engine = scene, engine
        self.dt = scene.dt if dt is None else dt
        self.delta0 = scene.static_overlaps
        self.scale = energy.impulse_energy(scene)
        self.e0 = float(energy.excess_energy(scene, psi0, v0))
        self.worst = 0.0          # largest relative energy error seen
        self.last = np.nan        # (E - E0) / impulse energy at the last check, signed

    def check(self, psi, v) -> str | None:
        self.last = np.nan
        if not (np.isfinite(psi).all() and np.isfinite(v).all()):
            return "positions or velocities are no longer finite (NaN or inf)"
        deepest = float((self.delta0 + energy.overlap_changes(psi)).max())
        if deepest > self.scene.max_overlap:
            return (f"an overlap reached {deepest:.4g}, beyond the contact table's range "
                    f"(max overlap {self.scene.max_overlap:.4g})")
        if self.scale > 0.0:
            self.last = (float(energy.excess_energy(self.scene, psi, v)) - self.e0) / self.scale
            error = abs(self.last)
            self.worst = max(self.worst, error)
            if error > ENERGY_THRESHOLD:
                return (f"the total energy moved by {error:.3g} of the impulse's energy "
                        f"(threshold {ENERGY_THRESHOLD:g})")
        return None

    def enforce(self, step: int, psi, v) -> None:
        cause = self.check(psi, v)
        if cause is not None:
            raise StabilityError(self.engine, cause, step, suggested_timestep(self.scene, self.dt))


def lammps_blowup(exc: EngineError) -> bool:
    """Whether a LAMMPS error means the dynamics blew up (rather than a bad deck)."""
    return any(words in str(exc) for words in LAMMPS_BLOWUPS)


def check_lammps_energy(scene, steps, totals, magnitudes, reference_error=None) -> dict:
    """The LAMMPS run's energy record (``energy.read_log``) judged against the
    threshold; raises StabilityError past it. LAMMPS sums absolute energies, so
    an error below its rounding (``energy.ROUNDING`` of their magnitude) is not
    resolved, and the check then says so rather than judging noise. Where the
    reference, same scheme and step, kept its energy (``reference_error``
    below the threshold), the step is not the cause: LAMMPS's contact table is."""
    scale = energy.impulse_energy(scene)
    record = {"threshold": ENERGY_THRESHOLD, "checks": int(len(totals))}
    if len(totals) == 0:
        return {**record, "status": "not recorded", "max_rel_error": None}

    def fail(cause, step):
        table = reference_error is not None and reference_error <= ENERGY_THRESHOLD
        advice = (f"the reference kept its energy to {reference_error:.2g} at the same step, so "
                  f"LAMMPS's contact table ({scene.table_length} knots, {scene.table_style}) is "
                  "the cause: use more --table-points or --table-style spline") if table else None
        raise StabilityError("LAMMPS", cause, step, suggested_timestep(scene, scene.dt), advice)

    if not np.isfinite(totals).all():
        fail("the total energy is no longer finite (NaN or inf)",
             int(steps[np.argmax(~np.isfinite(totals))]))
    floor = energy.ROUNDING * float(np.max(magnitudes))
    if scale <= 0.0 or floor >= ENERGY_THRESHOLD * scale:
        return {**record, "status": "not resolved", "max_rel_error": None,
                "rounding_floor": floor / scale if scale > 0 else None}
    errors = np.abs(totals - totals[0]) / scale
    worst = int(np.argmax(errors))
    if errors[worst] > ENERGY_THRESHOLD:
        fail(f"the total energy moved by {errors[worst]:.3g} of the impulse's energy "
             f"(threshold {ENERGY_THRESHOLD:g})", int(steps[worst]))
    return {**record, "status": "passed", "max_rel_error": float(errors[worst]),
            "rounding_floor": floor / scale}
