"""LAMMPS against the reference integrator, probe by probe and sample by sample.

The figure of merit at a probe is ``max_t |v_L - v_R| / max_t |v_R|``. Only
probes the signal reached (their record reaches ``REACH_FRACTION * v_impulse``)
count toward the verdict, which allows ``tolerance * max|v_R| + noise_floor``.

The floor is LAMMPS's own velocity noise, absolute: it does not shrink with
the impulse, so for weak impulses it outgrows any relative figure. On a quiet
1000-grain chain it is 3e-11 (``NOISE_FLOOR``, the default, allows three
times that). On a moving chain every position update is rounded to an ulp of
the largest coordinate ``Z``; those errors add up like a random walk over the
steps, and a position error ``dx`` moves a velocity by ``omega dx``: the noise
grows as ``omega ulp(Z) sqrt(steps)``, independent of the impulse
(``rounding_floor(scene)``, the floor to use for a scene's run).

Each verdict records ``resolution``: the floor over the smallest reached
probe's ``max|v_R|``, the smallest relative difference the check can resolve
there. Below ~1e-5 of an impulse that figure, not the tolerance, is the
precision the cross-check vouches for. A quiet chain (v_i = 0) is judged by
the absolute difference against ``QUIET_TOLERANCE``.
"""

from __future__ import annotations

import math

import numpy as np

from .observables import REACH_FRACTION
from ..engines.trajectory import Trajectory

QUIET_TOLERANCE = 5e-7   # absolute velocity, as for a chain that must stay at rest
NOISE_FLOOR = 1e-10      # absolute velocity: three times LAMMPS's measured rounding noise
# max|v_L - v_R| over omega * ulp(Z) * sqrt(steps), measured on 14 moving chains
# (300 to 1e5 grains, Z from 21 to 3e5, p 1 to 3, v_i 1e-6 to 1e-3, 2e3 to 2e5
# steps): 0.33 to 0.80; the floor allows 2.5 times the largest
ROUNDING_GAIN = 2.0


def rounding_floor(plan, lay) -> float:
    """Bound on LAMMPS's absolute velocity noise in ``plan``'s run on the deck
    ``lay`` (``engines.deck.layout``): ``ROUNDING_GAIN * omega * ulp(Z) *
    sqrt(steps)``, with ``omega`` the stiffest contact the signal crosses
    (``bounds.signal_omega``) and ``Z`` the largest coordinate of the deck;
    never below ``NOISE_FLOOR``."""
    z = lay.largest_coordinate
    noise = ROUNDING_GAIN * plan.bounds.signal_omega * float(np.spacing(z)) * math.sqrt(plan.steps)
    return max(NOISE_FLOOR, noise)


def compare(lammps: Trajectory, ref: Trajectory, v_impulse: float, tolerance: float,
            noise_floor: float = NOISE_FLOOR) -> dict:
    if lammps.velocity.shape != ref.velocity.shape or not np.allclose(lammps.time, ref.time):
        return {"status": "failed", "reason": "LAMMPS and reference sampled different times",
                "max_rel_velocity_diff": None, "tolerance": tolerance}
    dv = np.abs(lammps.velocity - ref.velocity).max(axis=0)
    vmax = np.abs(ref.velocity).max(axis=0)
    dd = np.abs(lammps.displacement - ref.displacement).max(axis=0)
    dmax = np.abs(ref.displacement).max(axis=0)
    reached = vmax >= REACH_FRACTION * v_impulse if v_impulse > 0 else np.zeros(len(vmax), bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.where(vmax > 0, dv / vmax, np.nan)
        rel_d = np.where(dmax > 0, dd / dmax, np.nan)
    snap = (float(np.abs(lammps.snapshot_velocity - ref.snapshot_velocity).max())
            if lammps.snapshot_velocity.shape == ref.snapshot_velocity.shape
            and lammps.snapshot_velocity.size else None)
    if reached.any():
        worst = float(np.max(rel[reached]))
        ok = bool(np.all(dv[reached] <= tolerance * vmax[reached] + noise_floor))
        verdict = {"max_rel_velocity_diff": worst, "tolerance": tolerance,
                   "noise_floor": noise_floor,
                   "resolution": noise_floor / float(np.min(vmax[reached])),
                   "worst_grain": int(lammps.grain[reached][np.argmax(rel[reached])])}
    else:
        worst_abs = float(dv.max())
        ok = worst_abs <= QUIET_TOLERANCE
        verdict = {"max_rel_velocity_diff": None, "max_abs_velocity_diff": worst_abs,
                   "tolerance_abs": QUIET_TOLERANCE}
    return {
        "status": "passed" if ok else "failed",
        **verdict,
        "max_abs_velocity_lammps": float(np.abs(lammps.velocity).max()),
        "max_abs_snapshot_velocity_diff": snap,
        "probes": [
            {"grain": int(g), "reached": bool(r), "max_abs_v": float(vm), "max_abs_dv": float(d),
             "rel_velocity_diff": None if not np.isfinite(x) else float(x),
             "rel_displacement_diff": None if not np.isfinite(y) else float(y)}
            for g, r, vm, d, x, y in zip(lammps.grain, reached, vmax, dv, rel, rel_d)
        ],
    }


def in_units(check: dict, units) -> dict:
    """A verdict with its absolute velocities in SI for a physical scene (the
    comparison itself is made in the run's units)."""
    if units.system == "program":
        return check
    v = units.velocity
    out = dict(check)
    for key in ("noise_floor", "max_abs_velocity_lammps", "max_abs_snapshot_velocity_diff",
                "max_abs_velocity_diff", "tolerance_abs"):
        if out.get(key) is not None:
            out[key] = out[key] * v
    out["probes"] = [{**p, "max_abs_v": p["max_abs_v"] * v, "max_abs_dv": p["max_abs_dv"] * v}
                     for p in check.get("probes", [])]
    return out
