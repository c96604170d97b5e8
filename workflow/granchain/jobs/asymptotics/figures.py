"""The study's figures: local exponents against depth, the displacement peak
by definition, the fit ranges against the paper, the Airy front."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .study import MATCH_SIGMAS, QUANTITIES, Study, paper_range
from .tables import definition_rows, front_local
from ..paper import PAPER
from ... import plots
from ...analysis import definitions, local
from ...model import theory


FIGURE_FRONT_FROM = 10.0    # the front's curves are drawn from this depth


def fig_local(chains: dict, study: Study, path: Path):
    from matplotlib.ticker import NullFormatter
    axes = plots.grid(2, 3, size=(5.0, 3.6))
    colors = {p: f"C{i}" for i, p in enumerate(study.ps)}
    for ax, q in zip(axes, QUANTITIES):
        for (engine, p, v, n), ch in sorted(chains.items()):
            if engine != "reference":
                continue
            d, a, e = local.local_exponents(*ch.series(q))
            if not len(d):
                continue
            strong = v == max(study.impulses)
            ax.plot(d, a, "-" if strong else "--", color=colors[p], lw=1.0,
                    label=f"p = {p:g}, v_i = {v:g}")
            if strong:
                ax.fill_between(d, a - e, a + e, color=colors[p], alpha=0.2, lw=0)
                ax.axhline(theory.weak_exponents(p)[q], color=colors[p], ls=":", lw=0.9)
                deep = d[d >= FIGURE_FRONT_FROM]   # shallower the front is no description
                ax.plot(deep, front_local(ch.scene, deep, q), "-.", color=colors[p], lw=0.7)
                ax.plot(deep, front_local(ch.scene, deep, q, continuum_source=True),
                        ls=(0, (4, 1, 1, 1, 1, 1)), color=colors[p], lw=0.6)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xlabel("depth h (grains)")
        ax.set_ylabel(f"local exponent of {q}")
        ax.set_title(f"{q}: dotted Sec. III, dash-dot Airy front,\n"
                     "dash-dot-dot Airy front with the continuum's source", fontsize="small")
    axes[0].legend(fontsize="x-small", frameon=False)
    ax = axes[5]
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine == "reference" and v == max(study.impulses):
            h, y = ch.series("velocity")
            ok = np.isfinite(y) & (y > 0)
            ax.loglog(h[ok], y[ok] / y[ok][0], "o", ms=2.5, mfc="none", color=colors[p],
                      label=f"p = {p:g}")
    ax.set_xlabel("depth h (grains)")
    ax.set_ylabel("leading velocity peak / its value at grain 1")
    ax.set_title(f"v_i = {max(study.impulses):g}, N = {study.grains}")
    ax.legend(fontsize="small", frameon=False)
    plots.save(axes, path)


def fig_definitions(chains: dict, study: Study, path: Path):
    axes = plots.grid(1, 2, size=(5.6, 4.0))
    ch = chains.get(("reference", 1.5, max(study.impulses), study.grains))
    if ch is not None:
        ax = axes[0]
        for name in definitions.NAMES:
            if name == "compression":
                continue
            d, a, e = local.local_exponents(*ch.definition(name))
            if len(d):
                ax.plot(d, a, lw=0.9, label=name)
        ax.axhline(theory.weak_exponents(1.5)["displacement"], color="k", ls=":", lw=0.9,
                   label="Eq. 18")
        ax.axhspan(PAPER["displacement"][0] - PAPER["displacement"][1],
                   PAPER["displacement"][0] + PAPER["displacement"][1], color="0.7", alpha=0.6,
                   label="paper ± its error")
        lo, hi = paper_range()
        ax.axvspan(lo, hi, color="C9", alpha=0.08, label="paper's range (ours)")
        ax.set_xscale("log")
        ax.set_ylim(-0.2, 0.05)
        ax.set_xlabel("depth h (grains)")
        ax.set_ylabel("local exponent of the displacement peak")
        ax.set_title("p = 3/2, v_i = 1e-3: definitions of the peak")
        ax.legend(fontsize="x-small", frameon=False)
    rows = [r for r in definition_rows(chains, study) if r["engine"] == "reference"
            and r["v_impulse"] == max(study.impulses)]
    ax = axes[1]
    names = [r["definition"] for r in rows]
    x = np.arange(len(rows))
    for dx, tag, label in ((-0.18, "paper_range", "over the paper's range"),
                           (0.18, "deep_range", "over depth/24 to the deepest grain")):
        ax.errorbar(x + dx, [r[f"{tag}_exponent"] for r in rows],
                    yerr=[(r[f"{tag}_stderr"] or 0) + (r[f"{tag}_systematic"] or 0) for r in rows],
                    fmt="o", ms=4, capsize=2, label=label)
    ax.axhspan(PAPER["displacement"][0] - PAPER["displacement"][1],
               PAPER["displacement"][0] + PAPER["displacement"][1], color="0.7", alpha=0.6)
    ax.axhline(theory.weak_exponents(1.5)["displacement"], color="k", ls=":", lw=0.9)
    ax.set_xticks(x, names, rotation=30, ha="right", fontsize="small")
    ax.set_ylabel("fitted exponent")
    ax.set_ylim(-0.2, 0.05)
    ax.set_title("exponent by definition (compression: force, off scale if so)")
    ax.legend(fontsize="x-small", frameon=False)
    plots.save(axes, path)


def fig_fit_ranges(rows: list[dict], path: Path):
    axes = plots.grid(1, 4, size=(4.2, 3.9))
    lo = np.array([r["lo"] for r in rows])
    hi = np.array([r["hi"] for r in rows])
    every = np.array([r["all_four"] for r in rows], bool)
    for ax, q in zip(axes, ("velocity", "displacement", "width", "rise_time")):
        if not rows:
            break
        b = np.array([r[q] for r in rows])
        err = np.array([r[f"{q}_stderr"] for r in rows])
        z = (b - PAPER[q][0]) / np.hypot(PAPER[q][1], np.nan_to_num(err))
        art = ax.scatter(lo, hi, c=np.clip(z, -10, 10), cmap="coolwarm", vmin=-10, vmax=10, s=9,
                         marker="s")
        m = np.array([r[f"{q}_match"] for r in rows], bool)
        ax.scatter(lo[m], hi[m], facecolors="none", edgecolors="k", s=14, lw=0.5,
                   label=f"within {MATCH_SIGMAS:g} errors ({m.sum()})")
        if every.any():
            ax.scatter(lo[every], hi[every], marker="*", color="gold", s=40,
                       label=f"all four ({every.sum()})")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("fit from depth")
        ax.set_ylabel("fit to depth")
        ax.set_title(f"{q}: paper {PAPER[q][0]:+.4f} ± {PAPER[q][1]:.4f}", fontsize="small")
        ax.legend(fontsize="x-small", frameon=False, loc="lower right")
        ax.figure.colorbar(art, ax=ax, label="(fit - paper) / combined error", shrink=0.8)
    plots.save(axes, path)


def fig_front(rows: list[dict], study: Study, path: Path):
    axes = plots.grid(1, 4, size=(4.2, 3.6))
    titles = {"peak_lag": "(t_peak - tau) / s", "rise": "rise time / s",
              "peak_ratio": "second / leading velocity peak", "width": "FWHM / (c s)"}
    for ax, m in zip(axes, titles):
        for i, p in enumerate(study.ps):
            for v in study.impulses:
                sel = [r for r in rows if r["measure"] == m and r["p"] == p and r["v_impulse"] == v]
                if sel:
                    ax.semilogx([r["depth"] for r in sel], [r["measured"] for r in sel],
                                "o-" if v == max(study.impulses) else "s--", color=f"C{i}", ms=3,
                                lw=0.8, mfc="none", label=f"p = {p:g}, v_i = {v:g}")
        sel = [r for r in rows if r["measure"] == m]
        if sel:
            ax.axhline(sel[0]["airy"], color="k", ls=":", lw=1, label="Airy front")
        ax.set_xlabel("depth h (grains)")
        ax.set_title(titles[m])
    axes[0].legend(fontsize="x-small", frameon=False)
    plots.save(axes, path)
