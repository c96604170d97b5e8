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
(``rounding_floor(plan, lay)``, the floor to use for a plan's run).

Each verdict records ``resolution``: the floor over the smallest reached
probe's ``max|v_R|``, the smallest relative difference the check can resolve
there. Where it exceeds the tolerance the check could not fail on a LAMMPS
error of the tolerance's size: the verdict is then ``unresolved``, never
``passed``. A plan whose predicted resolution (``predicted_resolution``: the
floor over the plan's estimate of the smallest peak a probe reaches,
``model.plan.smallest_peak``) exceeds the cross-check's tolerance is refused
before LAMMPS starts (``refuse_unresolvable``), unless the caller accepts that
precision. A quiet chain (v_i = 0) is judged by the absolute difference
against ``QUIET_TOLERANCE``.
"""

from __future__ import annotations

import math

import numpy as np

from .observables import REACH_FRACTION
from ..engines.trajectory import Trajectory

QUIET_TOLERANCE = 5e-7   # absolute velocity, as for a chain that must stay at rest
NOISE_FLOOR = 1e-10      # absolute velocity: three times LAMMPS's measured rounding noise
# max|v_L - v_R| over omega * u * sqrt(steps), u the rms ulp of the deck's
# coordinates (granchain precision, results/asymptotics/lammps_precision.csv:
# 1e3 to 1e5 grains, v_i 1e-6 to 1e-2, where rounding is all LAMMPS adds), and
# the default scene (3000 grains, 1.6e5 steps) on decks of contact distance 1.5
# to 1.05 x the largest overlap: 0.79 to 0.84); the floor allows 2.5 times that
ROUNDING_GAIN = 2.0
STATUSES = ("passed", "failed", "unresolved")


def rms_ulp(positions) -> float:
    """Root mean square of the ulp of each coordinate (``np.spacing``): the size
    of the rounding of a position update, averaged over the chain."""
    z = np.abs(np.asarray(positions, dtype=float))
    return float(np.sqrt(np.mean(np.spacing(z) ** 2)))


def rounding_floor(plan, lay) -> float:
    """Bound on LAMMPS's absolute velocity noise in ``plan``'s run on the deck
    ``lay`` (``engines.deck.layout``): ``ROUNDING_GAIN * omega * u *
    sqrt(steps)``, with ``omega`` the stiffest contact the signal crosses
    (``bounds.signal_omega``) and ``u`` the rms ulp of the deck's coordinates
    (``rms_ulp``); never below ``NOISE_FLOOR``."""
    noise = (ROUNDING_GAIN * plan.bounds.signal_omega * rms_ulp(lay.positions)
             * math.sqrt(plan.steps))
    return max(NOISE_FLOOR, noise)


def predicted_resolution(plan, lay) -> float | None:
    """The resolution the cross-check of ``plan``'s run on ``lay`` is predicted
    to reach: ``rounding_floor`` over ``model.plan.smallest_peak`` (an estimate
    from below of the smallest leading peak a probe sees, so the prediction
    errs on the side of too large). None for a chain without an impulse."""
    from ..model.plan import smallest_peak
    peak = smallest_peak(plan)
    return None if peak is None else rounding_floor(plan, lay) / peak


def refuse_unresolvable(plan, lay, accept_precision: float | None = None) -> float | None:
    """Refuse (InputError) a LAMMPS run whose cross-check could not fail: its
    predicted resolution exceeds the cross-check's tolerance (LAMMPS's share
    of the budget) and is more than ``accept_precision`` (None: accept
    nothing beyond the tolerance). Returns the predicted resolution (None for
    the reference alone or a chain without an impulse)."""
    from ..errors import InputError
    if plan.scene.engine != "lammps":
        return None
    predicted = predicted_resolution(plan, lay)
    tolerance = plan.budget.crosscheck_tolerance
    if predicted is None or predicted <= tolerance:
        return predicted
    if accept_precision is not None and predicted <= accept_precision:
        return predicted
    peak = predicted / rounding_floor(plan, lay)
    enough = _round_up(predicted)
    accepted = ("" if accept_precision is None
                else f" (more than the accepted {accept_precision:.2g})")
    raise InputError(
        "engine", plan.scene.engine,
        f"LAMMPS's rounding on {plan.grains} grains is predicted at {predicted:.2g} of the "
        f"weakest probed peak{accepted}, beyond the cross-check's tolerance {tolerance:.2g} "
        f"(floor {rounding_floor(plan, lay):.2g} over a peak of {1.0 / peak:.2g}), so the check "
        f"could not fail; use engine=reference, a looser tolerance=X (its share 0.35 x X must "
        f"reach {enough:.2g}), a shorter chain (grains=N), or accept_precision={enough:.2g} "
        f"to run it with the cross-check reported unresolved")


def _round_up(x: float) -> float:
    """``x`` to two significant digits, rounded up (advice that must suffice)."""
    e = math.floor(math.log10(x)) - 1
    return math.ceil(x / 10.0 ** e - 1e-9) * 10.0 ** e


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
