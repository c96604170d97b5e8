"""The error budget: from a tolerance on peak velocity to the run's knobs.

``tolerance`` is the relative error allowed on the leading velocity peak at
every probe, against the converged solution. It is split in three shares:

- ``timestep``: velocity Verlet's error on the peak, ``e = C_STEP / p**2 *
  (omega dt)**2``, with omega = sqrt(k/m) of the stiffest contact the signal
  crosses (the deepest probe's, with the impulse's dynamic overlap). Measured
  by ``granchain bench`` on p = 1.2, 1.5, 2.0, weak and strong: C = 0.19, 0.13,
  0.07 (times p**2: 0.27, 0.29, 0.28); 0.30 is used. Fewer steps are the only
  saving that counts, so this share is the largest. Damped contacts add a
  first-order term (both engines evaluate the damping at the half-step
  velocity): ``C * zeta * omega dt``, with ``zeta = c omega / k`` the damping
  number (``damping_slope``). Measured on chains whose contacts open
  (horizontal, p = 3/2, depths to 200): up to 1.4 zeta omega dt for the
  viscoelastic law (1.5 is used), up to 3.2 for constant restitution, whose
  weight ``delta**(1/4)`` is stiffest where contacts open (3.5 is used). Where
  gravity or a precompression keeps every contact closed the term is smaller:
  up to 0.32 (vertical chains of 400 and 3000 grains, both laws; 0.35 is
  used). The step meets the share with both terms.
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
# damped contacts: C zeta omega dt, C by law where contacts open, C_DAMP_CLOSED where none can
C_DAMP = {"viscoelastic": 1.5, "restitution": 3.5}
C_DAMP_CLOSED = 0.35


def timestep_error(omega: float, dt: float, p: float, slope: float = 0.0) -> float:
    """The step's predicted error; ``slope``: the damping's first-order term per
    ``omega dt`` (``damping_slope``)."""
    error = C_STEP / (p * p) * (omega * dt) ** 2
    return error if not slope else error + slope * omega * dt


def timestep_for(omega: float, p: float, tolerance: float, slope: float = 0.0) -> float:
    """Largest step whose predicted error is the timestep share of ``tolerance``
    (``slope``: the damping's, 0 for elastic contacts)."""
    if not omega > 0:
        return math.inf
    if not slope:
        return math.sqrt(SHARES["timestep"] * tolerance * p * p / C_STEP) / omega
    a, share = C_STEP / (p * p), SHARES["timestep"] * tolerance
    return 2.0 * share / (slope + math.sqrt(slope * slope + 4.0 * a * share)) / omega


def damping_slope(damping, omega: float, p: float, closed: bool = False) -> float:
    """``C zeta`` of the damped contacts (``model.dissipation``), zeta = c omega / k:
    the viscoelastic law's largest A times omega, the restitution law's gamma /
    sqrt(p); ``closed``: no contact can open; 0 without damping."""
    if damping is None:
        return 0.0
    if damping.law == "viscoelastic":
        zeta = float(max(damping.times)) * omega
    else:
        zeta = damping.gamma / math.sqrt(p)
    return (C_DAMP_CLOSED if closed else C_DAMP[damping.law]) * zeta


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
