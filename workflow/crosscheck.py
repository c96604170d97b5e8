"""LAMMPS against the reference integrator, probe by probe and sample by sample.

The figure of merit at a probe is ``max_t |v_L - v_R| / max_t |v_R|``. Only
probes the signal reached (their record reaches ``REACH_FRACTION * v_impulse``)
count toward the verdict, which allows ``tolerance * max|v_R| + NOISE_FLOOR``:
LAMMPS's own velocity noise, measured at 3e-11 on a quiet 1000-grain chain,
sets a floor that a relative figure alone would hide for impulses below ~1e-5.
A quiet chain (v_i = 0) is judged by the absolute difference against
``QUIET_TOLERANCE``.
"""

from __future__ import annotations

import numpy as np

from .observables import REACH_FRACTION
from .trajectory import Trajectory

QUIET_TOLERANCE = 5e-7   # absolute velocity, as for a chain that must stay at rest
NOISE_FLOOR = 1e-10      # absolute velocity: three times LAMMPS's measured rounding noise


def compare(lammps: Trajectory, ref: Trajectory, v_impulse: float, tolerance: float) -> dict:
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
        ok = bool(np.all(dv[reached] <= tolerance * vmax[reached] + NOISE_FLOOR))
        verdict = {"max_rel_velocity_diff": worst, "tolerance": tolerance,
                   "noise_floor": NOISE_FLOOR,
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
