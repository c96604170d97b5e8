"""LAMMPS against the reference integrator, probe by probe and sample by sample.

The figure of merit at a probe is ``max_t |v_L - v_R| / max_t |v_R|``. Only
probes the signal reached (their record reaches ``REACH_FRACTION * v_impulse``)
count toward the verdict, which allows ``tolerance * max|v_R| + noise_floor``.

The floor is LAMMPS's own velocity noise, absolute: it does not shrink with
the impulse, so for weak impulses it outgrows any relative figure. On a quiet
1000-grain chain it is 3e-11 (``NOISE_FLOOR``, the default, allows three
times that). On a moving chain every position update is rounded to an ulp of
the grain's coordinate; those errors add up like a random walk over the steps
and spread along the chain, and a position error ``dx`` moves a velocity by
``omega dx``: the noise grows as ``omega u sqrt(steps)``, with ``u`` the rms
ulp of the chain's coordinates, independent of the impulse
(``model.precision.rounding_floor(plan, lay)``, the floor to use for a plan's run).

Each verdict records ``resolution``: the floor over the smallest reached
probe's ``max|v_R|``, the smallest relative difference the check can resolve
there. Where it exceeds the tolerance the check could not fail on a LAMMPS
error of the tolerance's size: the verdict is then ``unresolved``, never
``passed``. A plan whose predicted resolution (``model.precision``: the
floor over the plan's estimate of the smallest peak a probe reaches,
``model.precision.smallest_peak``) exceeds the cross-check's tolerance is
refused before LAMMPS starts (``model.precision.check``), unless the caller
accepts that precision. A quiet chain (v_i = 0) is judged by the absolute difference
against ``QUIET_TOLERANCE``.
"""

from __future__ import annotations

import numpy as np

from .observables import REACH_FRACTION
from ..engines.trajectory import Trajectory
from ..model.precision import NOISE_FLOOR

QUIET_TOLERANCE = 5e-7   # absolute velocity, as for a chain that must stay at rest
STATUSES = ("passed", "failed", "unresolved")


def compare(lammps: Trajectory, ref: Trajectory, v_impulse: float, tolerance: float,
            noise_floor: float = NOISE_FLOOR) -> dict:
    """The verdict on ``lammps`` against ``ref`` (same samples, the run's units):
    ``status`` (``STATUSES``), the worst relative velocity difference and where,
    the resolution, and every probe's figures (see the module)."""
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
        resolution = noise_floor / float(np.min(vmax[reached]))
        verdict = {"max_rel_velocity_diff": worst, "tolerance": tolerance,
                   "noise_floor": noise_floor, "resolution": resolution,
                   "worst_grain": int(lammps.grain[reached][np.argmax(rel[reached])])}
        if ok and resolution > tolerance:
            # the floor, not the tolerance, bounds what this check could see
            verdict["reason"] = (f"the rounding floor resolves {resolution:.2g} of the weakest "
                                 f"reached peak, more than the tolerance {tolerance:g}")
            ok = None
    else:
        worst_abs = float(dv.max())
        ok = worst_abs <= QUIET_TOLERANCE
        verdict = {"max_rel_velocity_diff": None, "max_abs_velocity_diff": worst_abs,
                   "tolerance_abs": QUIET_TOLERANCE}
    return {
        "status": "unresolved" if ok is None else "passed" if ok else "failed",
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
