"""What the README states in words, each statement computed from the tables."""

from __future__ import annotations

import math

import numpy as np

from .scenes import Chain
from .study import MATCH_SIGMAS, QUANTITIES, Study, paper_range
from .tables import THEORIES
from ..paper import PAPER
from ..report import num
from ...analysis import definitions, local, series
from ...model import theory


def limit_statements(rows: list[dict], study: Study) -> list[str]:
    out = []
    for r in rows:
        if r["v_impulse"] != max(study.impulses) or not np.isfinite(r["limit"]):
            continue
        err = (r["stderr"] or 0.0) + (r["systematic"] if np.isfinite(r["systematic"]) else 0.0)
        near = [name for key, name in (("saddle_theory", "Sec. III"),
                                       ("front_source", "the Airy front with the continuum's source"))
                if abs(r["limit"] - r[key]) <= 2 * err]
        gaps = {name: r["limit"] - r[key] for key, name in (
            ("saddle_theory", "Sec. III"), ("front_source", "the continuum's source"))}
        out.append(f"- p = {r['p']:g}, {r['quantity']}: limit {r['limit']:+.4f} ± {err:.4f} "
                   f"(h^-{r['lam']:.2f} approach, fitted from h = {r['from_depth']:.0f}); "
                   + ", ".join(f"{g:+.4f} from {k}" for k, g in gaps.items()) + "; "
                   + (f"within 2 errors of {' and '.join(near)}." if near
                      else "within 2 errors of neither."))
    return out


def local_statements(table: list[dict], study: Study) -> list[str]:
    out = []
    strong = max(study.impulses)
    for p in study.ps:
        for q in QUANTITIES:
            sel = [r for r in table if r["p"] == p and r["v_impulse"] == strong
                   and r["quantity"] == q and not r.get("deepest")]
            deep = [r for r in table if r["p"] == p and r["v_impulse"] == strong
                    and r["quantity"] == q and r.get("deepest")]
            if len(sel) < 2 or not deep:
                continue
            d = deep[0]
            gaps = {t: abs(d["local_exponent"] - d[t]) if np.isfinite(d[t]) else math.inf
                    for t in THEORIES}
            best = min(gaps.values())
            closer = " and ".join(THEORIES[t] for t in THEORIES if gaps[t] - best <= 1e-9)
            if "and" in closer:
                closer += " (equal here)"
            spread = max(r["local_exponent"] for r in sel) - min(r["local_exponent"] for r in sel)
            within = abs(d["local_exponent"] - d["saddle_theory"]) <= 2 * d["stderr"]
            out.append(f"- p = {p:g}, {q}: from {sel[0]['local_exponent']:+.4f} at h = "
                       f"{sel[0]['depth']:.0f} to {d['local_exponent']:+.4f} ± {d['stderr']:.4f} at "
                       f"h = {d['depth']:.0f} (spread {spread:.4f} over the table's depths); "
                       f"deepest, {d['local_exponent'] - d['saddle_theory']:+.4f} from Sec. III "
                       f"({'within' if within else 'beyond'} 2 stderr), "
                       f"{d['local_exponent'] - d['front_theory']:+.4f} from the Airy front, "
                       f"{d['local_exponent'] - d['front_source_theory']:+.4f} from it with the "
                       f"continuum's source; closest to {closer}.")
    return out


def front_statements(rows: list[dict], study: Study) -> list[str]:
    out = []
    for m in ("peak_lag", "rise", "peak_ratio", "width"):
        sel = [r for r in rows if r["measure"] == m and r["v_impulse"] == max(study.impulses)]
        if not sel:
            continue
        deepest = {}
        for r in sel:
            if r["p"] not in deepest or r["depth"] > deepest[r["p"]]["depth"]:
                deepest[r["p"]] = r
        text = "; ".join(f"p = {p:g}: {r['ratio']:.3f} at h = {r['depth']:.0f}"
                         for p, r in sorted(deepest.items()))
        worst = max(abs(r["ratio"] - 1.0) for r in deepest.values())
        out.append(f"- {m}, measured / Airy at the deepest depth: {text} "
                   f"({'within' if worst <= 0.05 else 'beyond'} 5 % for every p).")
    return out


def definition_statements(rows: list[dict]) -> list[str]:
    out = []
    target, sigma = PAPER["displacement"]
    eq18 = theory.weak_exponents(1.5)["displacement"]
    for r in rows:
        if r["engine"] != "reference" or r["definition"] == "compression":
            continue
        b, e = r["paper_range_exponent"], r["paper_range_stderr"]
        if not np.isfinite(b):
            continue
        ok = abs(b - target) <= MATCH_SIGMAS * math.hypot(sigma, e)
        out.append(f"- v_i = {r['v_impulse']:g}, {r['definition']}: {b:+.4f} over the paper's range, "
                   f"{b - target:+.4f} from the paper ({'reproduces' if ok else 'does not reproduce'} "
                   f"it within {MATCH_SIGMAS:g} errors), {b - eq18:+.4f} from Eq. 18; deeper "
                   f"({r['deep_range']}) {num(r['deep_range_exponent'])}.")
    return out


CROSSINGS_FROM = 10.0   # past the impulse's own transient (the fits' shallowest start)


def crossings(depth, alpha, value: float) -> list[float]:
    """Depths where the local exponent passes ``value`` (interpolated in ln h,
    ``series.crossing``)."""
    out = []
    for k in range(len(alpha) - 1):
        a0, a1 = alpha[k] - value, alpha[k + 1] - value
        if a0 == 0.0:
            out.append(float(depth[k]))
        elif a0 * a1 < 0.0:
            out.append(series.crossing(depth, alpha, k + 1, value))
    return out


def paper_statements(ch: Chain | None) -> list[str]:
    """Where on the p = 3/2, v_i = 1e-3 chain each of the paper's numbers is the local
    exponent, and what the local exponent does over results/paper's fit range."""
    if ch is None:
        return []
    lo, hi = paper_range()
    out = []
    for q in ("velocity", "displacement", "width", "rise_time"):
        d, a, e = local.local_exponents(*ch.series(q))
        if len(a) < 2:
            continue
        past = d >= CROSSINGS_FROM
        at = crossings(d[past], a[past], PAPER[q][0])
        m = (d >= lo) & (d <= hi)
        where = (", ".join(f"{x:.0f}" for x in at) if at else
                 f"nowhere from {CROSSINGS_FROM:g} to {d[-1]:.0f}")
        text = (f"- {q}: the paper's {PAPER[q][0]:+.4f} is the local exponent at h = {where}")
        if m.any():
            text += (f"; over results/paper's range {lo:.0f}-{hi:.0f} the local exponent goes from "
                     f"{a[m][0]:+.4f} to {a[m][-1]:+.4f}")
        text += f"; deepest, {a[-1]:+.4f} ± {e[-1]:.4f} at h = {d[-1]:.0f}."
        out.append(text)
    return out


def fit_range_summary(rows: list[dict], deepest: float) -> dict:
    info = {"ranges": len(rows), "deepest": deepest, "by_quantity": {}, "statements": []}
    if not rows:
        return info
    for q in ("velocity", "displacement", "width", "rise_time"):
        m = [r for r in rows if r[f"{q}_match"]]
        close = min(rows, key=lambda r: abs(r[q] - PAPER[q][0]) if np.isfinite(r[q]) else math.inf)
        info["by_quantity"][q] = {"count": len(m), "closest": close[q],
                                  "closest_range": f"{close['lo']:.0f}-{close['hi']:.0f}"}
    every = [r for r in rows if r["all_four"]]
    anydef = [r for r in rows if r["all_four_any_definition"]]
    info["all_four"] = len(every)
    info["all_four_any_definition"] = len(anydef)

    def score(r):
        return sum(((r[q] - PAPER[q][0]) / math.hypot(PAPER[q][1], r[f"{q}_stderr"] or 0.0)) ** 2
                   for q in ("velocity", "displacement", "width", "rise_time"))
    finite = [r for r in rows if all(np.isfinite(r[q]) for q in PAPER)]
    best = min(finite, key=score) if finite else None
    st = info["statements"]
    if every:
        lo = min(r["lo"] for r in every), max(r["lo"] for r in every)
        hi = min(r["hi"] for r in every), max(r["hi"] for r in every)
        st.append(f"- {len(every)} of {len(rows)} ranges reproduce all four numbers with this "
                  f"project's definitions (from grain {lo[0]:.0f}-{lo[1]:.0f}, to grain "
                  f"{hi[0]:.0f}-{hi[1]:.0f}).")
    else:
        st.append(f"- None of the {len(rows)} ranges reproduces all four numbers with this "
                  "project's definitions.")
    if anydef and not every:
        names = sorted({n for r in anydef for n in definitions.NAMES
                        if r[f"displacement_{n}_match"]})
        st.append(f"- {len(anydef)} reproduce all four when the displacement peak may take any "
                  f"of the definitions (those that do: {', '.join(names)}).")
    elif not anydef:
        st.append("- None does with any of the displacement definitions either.")
    if best is not None:
        st.append(f"- Closest range overall (least summed squared deviation in combined errors): "
                  f"{best['lo']:.0f}-{best['hi']:.0f}: velocity {best['velocity']:+.4f}, "
                  f"displacement {best['displacement']:+.4f}, width {best['width']:+.4f}, "
                  f"rise time {best['rise_time']:+.4f} (chi^2 {score(best):.1f} over 4).")
        info["best"] = {k: best[k] for k in ("lo", "hi", "velocity", "displacement", "width",
                                             "rise_time")}
    for q in ("velocity", "displacement", "width", "rise_time"):
        if info["by_quantity"][q]["count"] == 0:
            st.append(f"- No range reproduces the paper's {q} ({PAPER[q][0]:+.4f}); the closest "
                      f"is {info['by_quantity'][q]['closest']:+.4f} "
                      f"({info['by_quantity'][q]['closest_range']}).")
    return info
