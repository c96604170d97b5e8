"""What LAMMPS's log and errors say of a run: its energy record, judged, and
the errors that mean the dynamics blew up.

A granchain deck prints the total energy (kinetic, pair, and every external
field's) at the first and last step of each ``run``, to 17 digits;
``read_log`` reads those rows back and ``check_energy`` judges them against
the guards' threshold (``engines.guard``). ``failure`` turns a LAMMPS error
that means a blow-up into the StabilityError a run reports.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .names import LOG
from ..guard import ENERGY_THRESHOLD, energy_cause, suggested_timestep
from ...errors import EngineError, StabilityError
from ...model import energy

# LAMMPS's own errors that mean the dynamics blew up
LAMMPS_BLOWUPS = ("Pair distance < table inner cutoff", "Out of range atoms", "Lost atoms",
                  "Non-numeric atom coords", "Bond atoms missing")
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


def read_kinetic(path) -> tuple[np.ndarray, np.ndarray]:
    """Steps and kinetic energies (``c_ke``, the first column after ``Step``) of
    every thermo row of a granchain deck's log."""
    steps, ke = [], []
    reading = False
    with open(path, errors="replace") as fh:
        for line in fh:
            words = line.split()
            if len(words) >= 2 and words[0] == "Step" and words[1] == "c_ke":
                reading = True
                continue
            if reading:
                try:
                    step, value = int(float(words[0])), float(words[1])
                except (ValueError, IndexError):
                    reading = False
                    continue
                steps.append(step)
                ke.append(value)
    return np.array(steps, dtype=np.int64), np.array(ke, dtype=float)


def check_kinetic(plan, steps, kinetic, si: bool) -> dict:
    """A dissipative run's LAMMPS record judged: LAMMPS tallies no dissipated
    work, so its total energy is no test; but no state of a chain that only
    loses energy has more kinetic energy than the impulse gave it (the excess
    energy is kinetic plus the contacts' Bregman terms, both >= 0, and never
    grows). Past ``1 + ENERGY_THRESHOLD`` times that the run blew up
    (StabilityError)."""
    scale = energy.impulse_energy(plan)
    if si:
        u = plan.statics.units
        scale *= u.mass * u.velocity ** 2
    record = {"threshold": ENERGY_THRESHOLD, "checks": int(len(kinetic)),
              "check": "kinetic energy <= (1 + threshold) x the impulse's energy "
                       "(LAMMPS tallies no dissipated work)"}
    if len(kinetic) == 0 or not scale > 0:
        return {**record, "status": "not recorded", "max_kinetic_over_impulse": None}
    ratio = kinetic / scale
    worst = int(np.argmax(np.where(np.isfinite(ratio), ratio, np.inf)))
    if not np.isfinite(ratio[worst]) or ratio[worst] > 1.0 + ENERGY_THRESHOLD:
        cause = (energy_cause(math.nan) if not np.isfinite(ratio[worst]) else
                 f"the kinetic energy reached {ratio[worst]:.3g} times the impulse's energy, "
                 f"which a dissipative chain cannot (threshold 1 + {ENERGY_THRESHOLD:g})")
        raise StabilityError("LAMMPS", cause, int(steps[worst]), suggested_timestep(plan, plan.dt))
    return {**record, "status": "passed", "max_kinetic_over_impulse": float(ratio[worst])}


def blowup(exc: EngineError) -> bool:
    """Whether a LAMMPS error means the dynamics blew up (rather than a bad deck)."""
    return any(words in str(exc) for words in LAMMPS_BLOWUPS)


def failure(plan, folder: Path, exc: EngineError) -> EngineError:
    """LAMMPS's error as the workflow reports it: a blow-up (an overlap past
    the table, atoms lost) becomes a StabilityError that suggests a step."""
    if not blowup(exc):
        return exc
    steps = read_log(folder / LOG)[0] if (folder / LOG).exists() else []
    after = f" (after step {int(steps[-1])}, the last energy record)" if len(steps) else ""
    return StabilityError("LAMMPS", f"the dynamics blew up{after}: {str(exc).removeprefix('LAMMPS: ')}",
                          None, suggested_timestep(plan, plan.dt))


def check_energy(plan, table_length, steps, totals, magnitudes,
                 reference_error=None) -> dict:
    """The LAMMPS run's energy record (``read_log``) judged against the
    threshold; raises StabilityError past it. LAMMPS sums absolute energies, so
    an error below its rounding (``ROUNDING`` of their magnitude) is not
    resolved, and the check then says so rather than judging noise. Where the
    reference, same scheme and step, kept its energy (``reference_error``
    below the threshold), the step is not the cause: LAMMPS's contact table is."""
    scene = plan.scene
    scale = energy.impulse_energy(plan)
    record = {"threshold": ENERGY_THRESHOLD, "checks": int(len(totals))}
    if len(totals) == 0:
        return {**record, "status": "not recorded", "max_rel_error": None}

    def fail(cause, step):
        table = reference_error is not None and reference_error <= ENERGY_THRESHOLD
        advice = (f"the reference kept its energy to {reference_error:.2g} at the same step, so "
                  f"LAMMPS's contact table ({table_length} knots, {scene.table_style}) is "
                  "the cause: use a longer table (table_points=N) or table_style=spline") if table else None
        raise StabilityError("LAMMPS", cause, step, suggested_timestep(plan, plan.dt), advice)

    if not np.isfinite(totals).all():
        fail(energy_cause(math.nan), int(steps[np.argmax(~np.isfinite(totals))]))
    floor = ROUNDING * float(np.max(magnitudes))
    if scale <= 0.0 or floor >= ENERGY_THRESHOLD * scale:
        return {**record, "status": "not resolved", "max_rel_error": None,
                "rounding_floor": floor / scale if scale > 0 else None}
    errors = np.abs(totals - totals[0]) / scale
    worst = int(np.argmax(errors))
    cause = energy_cause(float(errors[worst]))
    if cause is not None:
        fail(cause, int(steps[worst]))
    return {**record, "status": "passed", "max_rel_error": float(errors[worst]),
            "rounding_floor": floor / scale}
