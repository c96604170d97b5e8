"""The error budget: from a tolerance on peak velocity to the run's knobs.

``tolerance`` is the relative error allowed on the leading velocity peak at
every probe, against the converged solution. It is split in three shares:

- ``timestep``: velocity Verlet's error on the peak, ``e = C_STEP / p**2 *
  (omega dt)**2``, with omega = sqrt(k/m) of the stiffest contact the signal
  crosses (the deepest probe's, with the impulse's dynamic overlap). Measured
  by ``granchain bench`` on p = 1.2, 1.5, 2.0, weak and strong: C = 0.19, 0.13,
  0.07 (times p**2: 0.27, 0.29, 0.28); 0.30 is used. Fewer steps are the only
  saving that counts, so this share is the largest.
- ``sampling``: the quartic peak refinement between samples, ``e = C_SAMPLE *
  (16 / S)**4`` at S samples per period of the top contact (measured 3e-4 at
  S = 16 on every benchmark scene). Samples are cheap (probes only).
- ``engine``: what LAMMPS adds to the reference's error at the same step (its
  contact table and the rounding of its absolute coordinates). The cross-check
  measures exactly this in every run, so this share is its tolerance.

The table is cheap at any length, so it is kept far below its share: its
spacing rule (see ``model.layout``) was measured to cost ~1e-6 at the
reference tolerance, and tightens as ``(tolerance / REFERENCE)**(1/4)``
(spline error goes as spacing**4) below it.
"""

from __future__ import annotations

import math

TOLERANCE = 1e-4          # default budget: relative error on peak velocity
REFERENCE = 1e-4          # the tolerance the table rules were measured at
SHARES = {"timestep": 0.55, "sampling": 0.10, "engine": 0.35}
C_STEP = 0.30             # timestep error: C_STEP / p**2 * (omega dt)**2
C_SAMPLE = 3e-4           # sampling error at SAMPLES_REF samples per period, ** 4
SAMPLES_REF = 16.0
# the model is measured for omega dt up to ~0.05; beyond a fifth of Verlet's
# stability limit the scheme's phase error is no longer a small correction
MAX_STEP_FRACTION = 0.1
MIN_SAMPLES = 8.0


def timestep_error(omega: float, dt: float, p: float) -> float:
    return C_STEP / (p * p) * (omega * dt) ** 2


def timestep_for(omega: float, p: float, tolerance: float) -> float:
    """Largest step whose predicted error is the timestep share of ``tolerance``."""
    if not omega > 0:
        return math.inf
    return math.sqrt(SHARES["timestep"] * tolerance * p * p / C_STEP) / omega


def sampling_error(samples_per_period: float) -> float:
    return C_SAMPLE * (SAMPLES_REF / samples_per_period) ** 4


def samples_for(tolerance: float) -> float:
    """Samples per period whose predicted error is the sampling share of ``tolerance``."""
    return max(MIN_SAMPLES, SAMPLES_REF * (C_SAMPLE / (SHARES["sampling"] * tolerance)) ** 0.25)


def engine_allowance(tolerance: float) -> float:
    """The cross-check's tolerance: LAMMPS's own share of the budget."""
    return SHARES["engine"] * tolerance


def table_factor(tolerance: float) -> float:
    """Scale of the table's spacing relative to the rules measured at REFERENCE."""
    return min(1.0, tolerance / REFERENCE) ** 0.25
