"""The paper's simulation section, reproduced: its scenes, figures and tables,
and the crossover it leaves open (Phys. Rev. E 63, 061310).

``reproduce(out)`` runs every scene of Figs. 1-4 as one sweep (stored and
resumable, see ``sweep``), then writes into ``out`` the figures (PNG), the
tables (CSV and JSON) and a README that sets our exponents beside the paper's
and the theory's. Every file is written to a temporary name and renamed, so
an interrupted run leaves the previous files whole.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from . import sweep
from .. import plots, record, store
from ..analysis import crossover, fits, local, observables
from ..engines import deck
from ..model import theory
from ..model.plan import plan as make_plan
from ..model.scene import Scene

# The paper's numbers for p = 3/2, v_i = 1e-3 (its statistical fit errors).
PAPER = {"displacement": (-0.0835, 0.0003), "velocity": (-0.2500, 0.0001),
         "width": (0.338, 0.004), "rise_time": (0.170, 0.002)}
QUANTITIES = fits.QUANTITIES
WEAK_LIMIT = 1e-2          # impulses up to this are the weakly nonlinear regime here
CROSSOVER_MIN_DEPTH = 5.0  # the first grains carry the impulse's own transient


@dataclasses.dataclass(frozen=True)
class Figures:
    """Which scenes make the figures."""

    name: str
    grains: int
    fig3_p: tuple = (1.2, 1.5, 2.0)
    impulses: tuple = tuple(float(v) for v in np.geomspace(1e-3, 1e3, 13))   # 2 per decade
    fig4_p: tuple = (1.1, 1.2, 1.35, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0)
    fig1_impulses: tuple = (1e-3, 1.0, 1e3)
    weak_impulse: float = 1e-3
    # the crossover study: 4 per decade where h_c falls inside a chain of 1e3-1e4 grains
    crossover_impulses: tuple = tuple(float(10 ** (k / 4)) for k in range(-2, 9))

    def base(self) -> Scene:
        # no figure or table uses the force the probes read: the probe dumps
        # hold the probes alone (Scene.forces)
        return Scene(grains=self.grains, forces=False)

    def fig3(self) -> list[Scene]:
        return sweep.expand(self.base(), {"p": list(self.fig3_p), "v_impulse": list(self.impulses)})

    def crossover(self) -> list[Scene]:
        return sweep.expand(self.base(), {"p": list(self.fig3_p),
                                          "v_impulse": list(self.crossover_impulses)})

    def fig4(self) -> list[Scene]:
        return [self.base().replace(p=p, v_impulse=self.weak_impulse) for p in self.fig4_p]

    def fig1(self) -> list[Scene]:
        return [self.base().replace(v_impulse=v) for v in self.fig1_impulses]

    def weak(self) -> Scene:
        return self.base().replace(v_impulse=self.weak_impulse)

    def scenes(self) -> list[Scene]:
        every = self.fig3() + self.crossover() + self.fig4() + self.fig1() + [self.weak()]
        return [_resolvable(s) for s in {sweep.key(s): s for s in every}.values()]


def _resolvable(scene: Scene) -> Scene:
    """``scene``, or the same scene with the reference engine alone where
    LAMMPS's cross-check is predicted not to resolve its tolerance (its
    rounding floor at the deepest probe beyond LAMMPS's share of the budget;
    ``crosscheck.refuse_unresolvable``): of the full plan, only p = 1.1 at
    v_i = 1e-3 (predicted 3.8e-5 against 3.5e-5). The reference is the more
    precise engine there, and the scene's record says it ran alone."""
    from ..analysis import crosscheck
    from ..errors import InputError
    pl = make_plan(scene)
    try:
        crosscheck.refuse_unresolvable(pl, deck.layout(pl))
    except InputError:
        return scene.replace(engine="reference")
    return scene


FULL = Figures("full", grains=3000)
QUICK = Figures("quick", grains=1000)
CANONICAL_DECKS = {"weak": 1e-3, "intermediate": 1.0, "strong": 1e3}   # p = 3/2, Fig. 1


def figures_for(quick: bool = False, grains: int | None = None) -> Figures:
    """The scenes ``reproduce`` runs; ``grains`` replaces their chain length."""
    figures = QUICK if quick else FULL
    return figures if grains is None else dataclasses.replace(figures, grains=int(grains))


# -- reading the stored scenes --------------------------------------------------

@dataclasses.dataclass
class Stored:
    """One finished scene as the sweep stored it."""

    scene: Scene
    folder: Path
    record: record.RunRecord

    @property
    def exponents(self) -> dict:
        return self.record.exponents

    def peaks(self) -> dict[str, np.ndarray]:
        table = store.read_csv(self.folder / "peaks.csv")
        return {c: table[c] for c in observables.COLUMNS}

    def drifts(self) -> dict[str, float]:
        """Each quantity's drift over its fit range: the spread of its local
        exponent there (``analysis.local.drift``; widths as interpolated to the
        probes), NaN where it was not fitted."""
        pk = self.peaks()
        series = {"velocity": pk["v_peak"], "displacement": pk["a_peak"], "speed": pk["speed"],
                  "width": pk["width"], "rise_time": pk["rise_time"]}
        out = {}
        for q in QUANTITIES:
            rng = (self.exponents.get(q) or {}).get("fit_range")
            out[q] = math.nan if not rng else local.drift(pk["depth"], series[q], *rng)["drift"]
        return out

    def snapshots(self):
        with np.load(self.folder / "snapshots.npz") as z:
            return z["time"], z["velocity"]


def _load(out: Path, scenes: list[Scene]) -> dict[str, Stored]:
    found = {}
    for s in scenes:
        k = sweep.key(s)
        folder = out / "scenes" / k
        rec = sweep.finished(folder)
        if rec is not None:
            found[k] = Stored(s, folder, rec)
    return found


def _get(stored, scene) -> Stored | None:
    return stored.get(sweep.key(scene))


# -- tables ---------------------------------------------------------------------

def exponent_rows(stored: dict[str, Stored]) -> list[dict]:
    """Every stored scene: its inputs, each exponent with its errors, and theory."""
    rows = []
    for st in sorted(stored.values(), key=lambda x: (x.scene.p, x.scene.v_impulse, x.scene.grains)):
        th = theory.weak_exponents(st.scene.p)
        row = {"p": st.scene.p, "v_impulse": st.scene.v_impulse, "grains": st.scene.grains}
        drifts = st.drifts()
        for q in QUANTITIES:
            f = st.exponents.get(q) or {}
            for suffix, name in (("", "exponent"), ("_stderr", "stderr"), ("_systematic", "systematic")):
                row[q + suffix] = math.nan if f.get(name) is None else f[name]
            row[f"{q}_drift"] = drifts[q]
            row[f"{q}_theory_weak"] = th[q]
        rows.append(row)
    return rows


def crossover_rows(plan: Figures, stored) -> list[dict]:
    """Crossover depth of the leading velocity peak for every (p, v_i) of Figs. 3
    and the crossover study."""
    rows = []
    scenes = {sweep.key(s): s for s in plan.fig3() + plan.crossover()}.values()
    for s in sorted(scenes, key=lambda x: (x.p, x.v_impulse)):
        st = _get(stored, s)
        if st is None:
            continue
        pk = st.peaks()
        keep = pk["depth"] >= CROSSOVER_MIN_DEPTH
        d, a = crossover.local_exponent(pk["depth"][keep], pk["v_peak"][keep])
        aw = theory.weak_exponents(s.p)["velocity"]
        hc = crossover.crossover_depth(d, a, aw)
        rows.append({"p": s.p, "v_impulse": s.v_impulse, "crossover_depth": hc,
                     "predicted_scale": crossover.predicted_depth(s.v_impulse, s.p, s.eta, s.mass,
                                                                  s.gravity),
                     "local_depth": d, "local_exponent": a, "weak": aw})
    return rows


def scaling_fits(rows: list[dict]) -> dict:
    """Per p: the power of v_i in the measured h_c, against the argument's 2p/(p+1)."""
    out = {}
    for p in sorted({r["p"] for r in rows}):
        sel = [r for r in rows if r["p"] == p and np.isfinite(r["crossover_depth"])]
        v = np.array([r["v_impulse"] for r in sel])
        hc = np.array([r["crossover_depth"] for r in sel])
        f = fits.power_law(v, hc)
        ratio = hc / np.array([r["predicted_scale"] for r in sel]) if sel else np.zeros(0)
        out[p] = {"points": len(sel), "exponent": f[0] if f else math.nan,
                  "stderr": f[1] if f else math.nan, "predicted": 2 * p / (p + 1),
                  "impulses": [float(x) for x in v],
                  "prefactor_ratio": float(np.exp(np.mean(np.log(ratio)))) if len(ratio) else math.nan}
    return out


# -- figures --------------------------------------------------------------------

def _val(f: dict | None) -> float:
    v = (f or {}).get("exponent")
    return math.nan if v is None else v


def _err(f: dict | None) -> float:
    """Statistical plus fit-range error; a missing one (JSON null) counts as 0."""
    return sum((f or {}).get(k) or 0.0 for k in ("stderr", "systematic"))


def fig1(plan, stored, path):
    axes = plots.grid(1, len(plan.fig1_impulses), size=(5.2, 3.8))
    for ax, s in zip(axes, plan.fig1()):
        st = _get(stored, s)
        if st is None:
            ax.set_title(f"v_i = {s.v_impulse:g}: not available")
            continue
        times, v = st.snapshots()
        plots.snapshots(times, v, s, ax=ax, count=4)
    plots.save(axes, path)


def fig2(plan, stored, path):
    st = _get(stored, plan.weak())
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
            sts = [_get(stored, s) for s in sweep.expand(plan.base(), {"p": [p], "v_impulse": list(plan.impulses)})]
            v = [st.scene.v_impulse for st in sts if st]
            vals = [(st.exponents.get(q) or {}) for st in sts if st]
            ax_line = plots.exponent_vs(v, [_val(f) for f in vals],
                                        [_err(f) for f in vals],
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
    sts = [st for st in (_get(stored, s) for s in plan.fig4()) if st]
    p = [st.scene.p for st in sts]
    for q, marker, eq in (("displacement", "o", "18"), ("velocity", "s", "22")):
        f = [(st.exponents.get(q) or {}) for st in sts]
        plots.exponent_vs(p, [_val(x) for x in f],
                          [_err(x) for x in f],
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


# -- the README -----------------------------------------------------------------

def _fmt(f: dict | None, digits=4, drift: float | None = None) -> str:
    if not np.isfinite(_val(f)):
        return "n/a"
    stat, sys = (f.get(k) for k in ("stderr", "systematic"))
    text = (f"{f['exponent']:+.{digits}f} ± {'n/a' if stat is None else f'{stat:.{digits}f}'} "
            f"(sys {'n/a' if sys is None else f'{sys:.{digits}f}'}")
    if drift is not None:
        text += f", drift {drift:.{digits}f}" if np.isfinite(drift) else ", drift n/a"
    return text + ")"


def _drifts(st) -> dict:
    return st.drifts() if st is not None else {q: None for q in QUANTITIES}


def readme(plan: Figures, stored, rows, scaling, fitted2, facts: dict) -> str:
    weak = _get(stored, plan.weak())
    th15 = theory.weak_exponents(1.5)
    lines = [
        f"# The paper reproduced ({plan.name}: {plan.grains} grains)",
        "",
        "Regenerated by `granchain reproduce" + (" --quick" if plan.name == "quick" else "") +
        "` from the committed code; every number below comes from the files beside this one.",
        f"{facts['scenes']} scenes ({facts['computed']} computed in this run, {facts['cached']} "
        f"reused), {facts['failed']} failed; this run took {facts['wall_s'] / 60:.1f} min, and "
        f"computing every scene took {facts['scene_s'] / 60:.1f} worker-minutes.",
        "Each scene: LAMMPS, cross-checked against the in-house integrator; exponents fitted "
        "over depth/24 to the deepest measured grain (definitions: docs/model.md).",
        "Errors: ± the fit's standard error, (sys) the change when the fit range moves by x1.5, "
        "(drift) the spread of the local exponent d ln y / d ln h over the fit range, each local "
        "slope fitted over x1.5 either side (analysis/local.py): how far the data are from one "
        "power law there.",
        "",
        "## p = 3/2, v_i = 1e-3: the paper, the theory, and this work",
        "",
        "| quantity | paper | theory (weak) | this work | drift over the fit range | this work - theory |",
        "|---|---|---|---|---|---|",
    ]
    eqs = {"velocity": "22", "displacement": "18", "speed": "11", "rise_time": "24", "width": "25"}
    weak_drift = _drifts(weak)
    for q in QUANTITIES:
        paper = PAPER.get(q)
        f = weak.exponents.get(q) if weak else None
        diff = f"{f['exponent'] - th15[q]:+.4f}" if f else "n/a"
        d = weak_drift[q]
        lines.append(f"| {q} | {f'{paper[0]:+.4f} ± {paper[1]:.4f}' if paper else '—'} | "
                     f"{th15[q]:+.4f} (Eq. {eqs[q]}) | {_fmt(f)} | "
                     f"{'n/a' if d is None or not np.isfinite(d) else f'{d:.4f}'} | {diff} |")
    if fitted2:
        lines += ["", "Second-leading peaks (Fig. 2b, 2d): velocity "
                  f"{_fmt(fitted2.get('v_peak2'))}, displacement {_fmt(fitted2.get('a_peak2'))}."]
    lines += ["", "## Weak impulse against p (Fig. 4, and Fig. 3's flat region)", "",
              "| p | velocity | theory | displacement | theory | speed | theory |", "|---|---|---|---|---|---|---|"]
    for s in plan.fig4():
        st = _get(stored, s)
        th = theory.weak_exponents(s.p)
        e = st.exponents if st else {}
        dr = _drifts(st)
        lines.append(f"| {s.p:g} | {_fmt(e.get('velocity'), drift=dr['velocity'])} | "
                     f"{th['velocity']:+.4f} | "
                     f"{_fmt(e.get('displacement'), drift=dr['displacement'])} | "
                     f"{th['displacement']:+.4f} | "
                     f"{_fmt(e.get('speed'), drift=dr['speed'])} | {th['speed']:+.4f} |")
    lines += ["", "## Exponents against the impulse (Fig. 3)", "",
              "| v_i | " + " | ".join(f"velocity, p = {p:g} | speed, p = {p:g}" for p in plan.fig3_p) + " |",
              "|---|" + "---|---|" * len(plan.fig3_p)]
    for v in plan.impulses:
        cells = []
        for p in plan.fig3_p:
            st = _get(stored, plan.base().replace(p=p, v_impulse=v))
            for q in ("velocity", "speed"):
                f = st.exponents.get(q) if st else None
                cells.append(f"{f['exponent']:+.4f}" if f else "n/a")
        lines.append(f"| {v:.3g} | " + " | ".join(cells) + " |")
    lines += ["", "## Beyond the paper: the crossover depth", "",
              "The local exponent d ln v_max / d ln h (figure `crossover.png`) is near 0 where the "
              "impulse's solitary wave dominates and tends to the weak value (Eq. 22) deeper down. "
              "h_c is where it reaches half that value. Argument: gravity matters once the weight "
              "above, m g h, is comparable to the solitary wave's force eta delta_s^p, with "
              "eta delta_s^(p+1) ~ m v^2, so h_c ~ (eta/(m g)) (m v^2/eta)^(p/(p+1)) ~ v^(2p/(p+1)).",
              "", "| p | impulses with a crossover in the chain | measured power of v_i | argued 2p/(p+1) | h_c / argued scale |",
              "|---|---|---|---|---|"]
    for p, f in scaling.items():
        rng = f"{min(f['impulses']):.3g} – {max(f['impulses']):.3g}" if f["impulses"] else "none"
        lines.append(f"| {p:g} | {f['points']} ({rng}) | {f['exponent']:.3f} ± {f['stderr']:.3f} | "
                     f"{f['predicted']:.3f} | {f['prefactor_ratio']:.3g} |")
    lines += ["", "## What differs, and why", ""] + facts["discussion"]
    lines += ["", "## Files", "",
              "- `fig1_snapshots.png`: velocity against depth, v_i = 1e-3, 1, 1e3 (p = 3/2).",
              "- `fig2_peaks.png`: leading and second-leading peaks of velocity and displacement, log-log, with fits.",
              "- `fig3_exponents_vs_impulse.png`: velocity and speed exponents against v_i for p = 1.2, 1.5, 2.0.",
              "- `fig4_exponents_vs_p.png`: displacement and velocity exponents against p, theory curves.",
              "- `crossover.png`: local exponents, crossover depth against v_i, and the collapse.",
              "- `exponents.csv` / `exponents.json`: every scene's exponents, errors and theory.",
              "- `crossover.csv` / `crossover.json`: h_c for every (p, v_i) and the scaling fits.",
              "- `sweep.json` / `sweep.csv`: the sweep's index (scene keys, status, cross-checks).",
              "- `scenes/`: the per-scene run folders (not committed; rebuilt on demand)."]
    return "\n".join(lines) + "\n"


def discussion(plan: Figures, stored, scaling, cross_rows) -> list[str]:
    """Statements about the differences, each computed here from the stored scenes."""
    out = []
    weak = _get(stored, plan.weak())
    if weak:
        th = theory.weak_exponents(1.5)
        for q in QUANTITIES:
            f = weak.exponents.get(q)
            if f:
                out.append(f"- {q}: {f['exponent']:+.4f} against theory {th[q]:+.4f} "
                           f"(difference {f['exponent'] - th[q]:+.4f}, fit errors {_err(f):.4f}).")
    fig3 = {sweep.key(s) for s in plan.fig3()}
    v15 = sorted((st.scene.v_impulse, _val(st.exponents.get("velocity")), st)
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
    fig4 = [st for st in (_get(stored, s) for s in plan.fig4()) if st and st.scene.p > 2.0]
    if fig4:
        def gap(st, q):
            f = st.exponents.get(q)
            th = theory.weak_exponents(st.scene.p)[q]
            return (math.nan, math.nan, th) if not f else (f["exponent"] - th, _err(f), th)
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


def _atomic_figure(fn, path: Path, *args):
    with store.new_file(path, suffix=".tmp.png") as tmp:
        return fn(*args, tmp)


def reproduce(out, quick: bool = False, jobs: int | None = None, decks: Path | None = None,
              quiet: bool = False, grains: int | None = None, scheduler: str | None = None,
              cluster: dict | None = None) -> dict:
    """Run the plan's scenes (reusing stored ones) and write every figure and table;
    ``grains`` replaces the plan's chain length; ``scheduler``/``cluster`` as
    for ``sweep.run``."""
    t0 = time.perf_counter()
    plan = figures_for(quick, grains)
    out = store.check_writable(out)
    scenes = plan.scenes()
    result = sweep.run(scenes, out, jobs=jobs, quiet=quiet, scheduler=scheduler, cluster=cluster)
    stored = _load(out, scenes)
    rows = exponent_rows(stored)
    cross = crossover_rows(plan, stored)
    scaling = scaling_fits(cross)

    columns = ["p", "v_impulse", "grains"] + [f"{q}{suffix}" for q in QUANTITIES
                                              for suffix in ("", "_stderr", "_systematic", "_drift",
                                                             "_theory_weak")]
    store.write_csv(out / "exponents.csv", rows, columns)
    store.write_atomic(out / "exponents.json", store.json_text({"paper": PAPER, "scenes": rows}))
    cross_table = [{k: r[k] for k in ("p", "v_impulse", "crossover_depth", "predicted_scale")}
                   for r in cross]
    store.write_csv(out / "crossover.csv", cross_table, ["p", "v_impulse", "crossover_depth", "predicted_scale"])
    store.write_atomic(out / "crossover.json", store.json_text({"scenes": cross_table, "scaling": scaling}))

    _atomic_figure(lambda path: fig1(plan, stored, path), out / "fig1_snapshots.png")
    fitted2 = _atomic_figure(lambda path: fig2(plan, stored, path), out / "fig2_peaks.png")
    _atomic_figure(lambda path: fig3(plan, stored, path), out / "fig3_exponents_vs_impulse.png")
    _atomic_figure(lambda path: fig4(plan, stored, path), out / "fig4_exponents_vs_p.png")
    _atomic_figure(lambda path: fig_crossover(plan, cross, scaling, path), out / "crossover.png")

    computed = sum(1 for e in result.entries if e["source"] == "computed")
    cached = sum(1 for e in result.entries if e["source"] == "cached")
    scene_s = sum(st.record.timings.get("total_s") or 0.0 for st in stored.values())
    facts = {"scene_s": scene_s, "scenes": len(scenes), "computed": computed, "cached": cached,
             "failed": len(result.failures), "wall_s": time.perf_counter() - t0,
             "discussion": discussion(plan, stored, scaling, cross)}
    store.write_atomic(out / "README.md", readme(plan, stored, rows, scaling, fitted2, facts))
    if decks is not None and plan == FULL:
        for name, v in CANONICAL_DECKS.items():
            s = plan.base().replace(v_impulse=v)
            folder = Path(decks) / name
            with store.staging(folder) as tmp:
                deck.write(make_plan(s), tmp)
                store.publish(tmp, folder)
    return {"out": str(out), "failures": result.failures,
            **{k: v for k, v in facts.items() if k not in ("discussion", "scene_s")}}
