"""The paper's figures (Figs. 1-4) and the crossover's, from the stored scenes."""

from __future__ import annotations

import math

import numpy as np

from .tables import get
from .. import sweep
from ... import plots
from ...analysis import fits
from ...model import theory
from ...model.plan import plan as make_plan
from ...views import animation, spacetime


def val(f: dict | None) -> float:
    v = (f or {}).get("exponent")
    return math.nan if v is None else v


def err(f: dict | None) -> float:
    """Statistical plus fit-range error; a missing one (JSON null) counts as 0."""
    return sum((f or {}).get(k) or 0.0 for k in ("stderr", "systematic"))


def _fig1_panels(plan, stored, path, size, draw):
    """One panel per impulse of Fig. 1: ``draw(ax, scene, stored)``."""
    axes = plots.grid(1, len(plan.fig1_impulses), size=size)
    for ax, s in zip(axes, plan.fig1()):
        st = get(stored, s)
        if st is None:
            ax.set_title(f"v_i = {s.v_impulse:g}: not available")
        else:
            draw(ax, s, st)
    plots.save(axes, path)


def fig1(plan, stored, path):
    def draw(ax, s, st):
        times, v = st.snapshots()
        plots.snapshots(times, v, s, ax=ax, count=4)
    _fig1_panels(plan, stored, path, (5.2, 3.8), draw)


def fig1_space_time(plan, stored, path):
    """Fig. 1's scenes as space-time maps: velocity over depth and time, each
    depth to its own largest speed, theory's leading front drawn over it."""
    def draw(ax, s, st):
        spacetime.from_folder(st.folder, ax=ax, source="probes")
        ax.set_title(f"p = {s.p:g}, v_i = {s.v_impulse:g}", fontsize="medium")
    _fig1_panels(plan, stored, path, (5.2, 4.2), draw)


def fig1_animation(plan, stored, path):
    """The weak scene of Fig. 1 animated from its snapshots (``views.animation``)."""
    st = get(stored, plan.weak())
    if st is not None:
        animation.animate(st.folder, path, source="snapshots")
    return st is not None


def fig2(plan, stored, path):
    st = get(stored, plan.weak())
    axes = plots.grid(2, 2, size=(5.0, 3.8))
    if st is None:
        plots.save(axes, path)
        return {}
    pk = st.peaks()
    lo, hi = fits.default_range(make_plan(st.scene))
    panels = (("v_peak", "leading velocity peak", "(a)"), ("v_peak2", "second-leading velocity peak", "(b)"),
              ("a_peak", "leading displacement peak", "(c)"), ("a_peak2", "second-leading displacement peak", "(d)"))
    fitted = {}
    for ax, (col, label, tag) in zip(axes, panels):
        f = fits.fit(pk["depth"], pk[col], lo, hi)
        fitted[col] = f
        plots.power_law(pk["depth"], pk[col], f, label, ax=ax)
        ax.set_xlabel("depth h (grains)")
        ax.set_ylabel("velocity" if col.startswith("v") else "displacement")
        ax.set_title(f"{tag} p = {st.scene.p:g}, v_i = {st.scene.v_impulse:g}")
        ax.legend(fontsize="small", frameon=False, loc="lower left")
    plots.save(axes, path)
    return fitted


def fig3(plan, stored, path):
    axes = plots.grid(1, 2, size=(5.6, 4.0))
    for ax, q, name in zip(axes, ("velocity", "speed"), ("leading grain velocity", "signal speed")):
        for p in plan.fig3_p:
            sts = [get(stored, s) for s in sweep.expand(plan.base(), {"p": [p], "v_impulse": list(plan.impulses)})]
            v = [st.scene.v_impulse for st in sts if st]
            vals = [(st.exponents.get(q) or {}) for st in sts if st]
            ax_line = plots.exponent_vs(v, [val(f) for f in vals],
                                        [err(f) for f in vals],
                                        f"p = {p:g}", ax=ax, logx=True)
            color = ax_line.lines[-1].get_color() if ax_line.lines else "k"
            ax.axhline(theory.weak_exponents(p)[q], color=color, ls=":", lw=0.8)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_xlabel("impulse v_i (program units)")
        ax.set_ylabel(f"exponent of {name}")
        ax.set_title(f"{'(a)' if q == 'velocity' else '(b)'} dotted: weak-impulse theory "
                     f"(Eq. {'22' if q == 'velocity' else '11'})")
        ax.legend(fontsize="small", frameon=False)
    plots.save(axes, path)


def fig4(plan, stored, path):
    ax = plots.grid(1, 1, size=(6.0, 4.4))[0]
    sts = [st for st in (get(stored, s) for s in plan.fig4()) if st]
    p = [st.scene.p for st in sts]
    for q, marker, eq in (("displacement", "o", "18"), ("velocity", "s", "22")):
        f = [(st.exponents.get(q) or {}) for st in sts]
        plots.exponent_vs(p, [val(x) for x in f],
                          [err(x) for x in f],
                          f"{q} (simulation)", ax=ax, marker=marker)
        grid_p = np.linspace(1.05, 3.05, 200)
        plots.theory_line(grid_p, [theory.weak_exponents(x)[q] for x in grid_p],
                          f"{q}, theory (Eq. {eq})", ax)
    ax.set_xlabel("contact exponent p")
    ax.set_ylabel("power-law exponent in depth")
    ax.set_title(f"leading peaks, v_i = {plan.weak_impulse:g}, N = {plan.grains}")
    ax.legend(fontsize="small", frameon=False)
    plots.save([ax], path)


def fig_crossover(plan, rows, scaling, path):
    axes = plots.grid(1, 3, size=(5.0, 3.9))
    ax = axes[0]
    for r in rows:
        if r["p"] == 1.5 and r["v_impulse"] >= 0.05:
            ax.semilogx(r["local_depth"], r["local_exponent"], lw=0.9, label=f"v_i = {r['v_impulse']:.3g}")
    if rows:
        ax.axhline(theory.weak_exponents(1.5)["velocity"], color="k", ls="--", lw=0.8, label="Eq. 22")
    ax.set_xlabel("depth h (grains)")
    ax.set_ylabel("local exponent d ln v_max / d ln h")
    ax.set_title("(a) p = 3/2: solitary to gravity-dominated")
    ax.legend(fontsize="x-small", frameon=False, ncol=2)
    ax = axes[1]
    for p in sorted(scaling):
        sel = [r for r in rows if r["p"] == p and np.isfinite(r["crossover_depth"])]
        if not sel:
            continue
        v = np.array([r["v_impulse"] for r in sel])
        hc = np.array([r["crossover_depth"] for r in sel])
        line, = ax.loglog(v, hc, "o", mfc="none", label=f"p = {p:g}: v_i^{scaling[p]['exponent']:.2f}")
        pred = np.array([r["predicted_scale"] for r in sel]) * scaling[p]["prefactor_ratio"]
        ax.loglog(v, pred, "--", color=line.get_color(), lw=0.8)
    ax.set_xlabel("impulse v_i")
    ax.set_ylabel("crossover depth h_c (grains)")
    ax.set_title("(b) dashed: h_c ~ v_i^(2p/(p+1))")
    ax.legend(fontsize="small", frameon=False)
    ax = axes[2]
    for r in rows:
        if np.isfinite(r["crossover_depth"]):
            ax.semilogx(r["local_depth"] / r["crossover_depth"], r["local_exponent"] / r["weak"],
                        lw=0.7, alpha=0.8)
    ax.axhline(1.0, color="k", ls="--", lw=0.8)
    ax.axhline(0.5, color="0.5", ls=":", lw=0.8)
    ax.set_xlabel("h / h_c")
    ax.set_ylabel("local exponent / weak-impulse exponent")
    ax.set_title("(c) collapse, every p and v_i")
    ax.set_ylim(-0.2, 1.4)
    plots.save(axes, path)
