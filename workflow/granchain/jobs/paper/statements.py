"""What differs from the paper and the theory, and why: statements, each
computed from the stored scenes (the README's "What differs" section)."""

from __future__ import annotations

import math

import numpy as np

from .figures import err, val
from .scenes import QUANTITIES, Figures
from .tables import get
from .. import sweep
from ...model import theory


def discussion(plan: Figures, stored, scaling, cross_rows) -> list[str]:
    """Statements about the differences, each computed here from the stored scenes."""
    out = []
    weak = get(stored, plan.weak())
    if weak:
        th = theory.weak_exponents(1.5)
        for q in QUANTITIES:
            f = weak.exponents.get(q)
            if f:
                out.append(f"- {q}: {f['exponent']:+.4f} against theory {th[q]:+.4f} "
                           f"(difference {f['exponent'] - th[q]:+.4f}, fit errors {err(f):.4f}).")
    fig3 = {sweep.key(s) for s in plan.fig3()}
    v15 = sorted((st.scene.v_impulse, val(st.exponents.get("velocity")), st)
                 for k, st in stored.items() if st.scene.p == 1.5 and k in fig3)
    if v15:
        vals = np.array([x[1] for x in v15])
        steps = np.diff(vals)
        falling = np.flatnonzero(steps < -0.002)
        text = (f"- Fig. 3, p = 3/2: the velocity exponent goes from {vals[0]:+.4f} at v_i = "
                f"{v15[0][0]:g} to {vals[-1]:+.4f} at v_i = {v15[-1][0]:g}")
        if len(falling):
            low = int(np.argmin(vals))
            dip = [v15[i + 1] for i in falling]
            worst_cc = max((x[2].record.crosscheck.get("max_rel_velocity_diff") or 0.0) for x in dip)
            text += (f"; it falls by more than 0.002 between neighbouring impulses at v_i = "
                     f"{', '.join(f'{x[0]:.3g}' for x in dip)}, to {vals[low]:+.4f} at v_i = "
                     f"{v15[low][0]:.3g} ({vals[low] - vals[0]:+.4f} from the weakest impulse), "
                     f"before it rises. LAMMPS and the in-house integrator agree on those scenes "
                     f"to {worst_cc:.1e} in velocity (their cross-checks).")
            overshoot = [r for r in cross_rows if r["p"] == 1.5 and np.isfinite(r["crossover_depth"])
                         and any(abs(r["v_impulse"] - x[0]) <= 1e-12 * x[0] for x in dip)]
            ratios = [(float(np.max(r["local_exponent"][r["local_depth"] > r["crossover_depth"]]
                                    / r["weak"])), r["v_impulse"]) for r in overshoot
                      if np.any(r["local_depth"] > r["crossover_depth"])]
            if ratios:
                top, v = max(ratios)
                text += (f" Past the crossover of those scenes the local exponent of the leading "
                         f"peak reaches {top:.2f} times the weak value (largest at v_i = {v:.3g}; "
                         "crossover.png, panels a and c).")
        else:
            text += "; monotone within 0.002 between neighbouring impulses."
        out.append(text)
    fig4 = [st for st in (get(stored, s) for s in plan.fig4()) if st and st.scene.p > 2.0]
    if fig4:
        def gap(st, q):
            f = st.exponents.get(q)
            th = theory.weak_exponents(st.scene.p)[q]
            return (math.nan, math.nan, th) if not f else (f["exponent"] - th, err(f), th)
        worst = max(fig4, key=lambda st: abs(gap(st, "velocity")[0]))
        dv, ev, tv = gap(worst, "velocity")
        dd, ed, _ = gap(worst, "displacement")
        out.append(f"- Fig. 4, p > 2: the largest velocity deviation from theory is at p = "
                   f"{worst.scene.p:g}: {dv + tv:+.4f} against {tv:+.4f}, {abs(dv) / ev:.0f} times "
                   f"its fit errors; the displacement there is {dd:+.4f} from theory "
                   f"({abs(dd) / ed:.0f} times its fit errors).")
    for p, f in scaling.items():
        if f["points"] >= 2:
            out.append(f"- Crossover, p = {p:g}: h_c ~ v_i^{f['exponent']:.2f} ± {f['stderr']:.2f} "
                       f"over {f['points']} impulses, against 2p/(p+1) = {f['predicted']:.2f}.")
    if weak:
        fitted = [f for f in (weak.exponents.get(q) for q in QUANTITIES) if f]
        larger = sum(1 for f in fitted if (f.get("systematic") or 0.0) > (f.get("stderr") or 0.0))
        out.append("- The paper's error bars are fit errors only and its fit range is not stated; "
                   f"ours add the fit-range systematic, larger than the statistical error for "
                   f"{larger} of the {len(fitted)} quantities at p = 3/2, v_i = "
                   f"{plan.weak_impulse:g}.")
    return out
