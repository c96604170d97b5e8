"""The study's tables, each a pure function of the stored chains: local
exponents and their deep limits, the Airy front's numbers, the fit ranges and
the definitions of the displacement peak, LAMMPS alongside."""

from __future__ import annotations

import functools
import math

import numpy as np

from .scenes import Chain
from .study import MATCH_SIGMAS, MIN_SPAN, QUANTITIES, Study, paper_range
from ..paper import PAPER
from ...analysis import definitions, fits, local
from ...model import theory
from ...model.plan import plan as make_plan
from ...model.scene import Scene


LOCAL_COLUMNS = ["p", "v_impulse", "quantity", "depth", "local_exponent", "stderr"]
FRONT_COLUMNS = ["p", "v_impulse", "measure", "depth", "measured", "airy", "ratio"]
LAMMPS_COLUMNS = ["p", "v_impulse", "grains", "status", "max_rel_velocity_diff", "tolerance",
                  "resolution", "fit_lo", "fit_hi", "velocity_lammps", "velocity_reference",
                  "displacement_lammps", "displacement_reference"]


def local_rows(chains: dict) -> list[dict]:
    """``local_exponents.csv``: every long chain, every quantity, every depth."""
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        for q in QUANTITIES:
            d, a, e = local.local_exponents(*ch.series(q))
            rows += [{"p": p, "v_impulse": v, "quantity": q, "depth": float(x),
                      "local_exponent": float(y), "stderr": float(z)} for x, y, z in zip(d, a, e)]
    return rows


FRONT_POINTS_PER_DECADE = 40   # the front's curve is sampled this densely for its local exponent


@functools.lru_cache(maxsize=64)
def _front_local_curve(scene: Scene, quantity: str, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    st = make_plan(scene).statics
    curves = theory.front_curves(st.overlaps, st.eta, st.mass, scene.p, sigma)
    n = len(curves["h"])
    grains = np.unique(np.round(np.geomspace(2, n - 1, int(FRONT_POINTS_PER_DECADE
                                                           * math.log10(n / 2)) + 2)).astype(int))
    d, a, _ = local.local_exponents(curves["h"][grains - 1], curves[quantity][grains - 1])
    return d, a


def front_local(scene: Scene, depth: np.ndarray, quantity: str,
                continuum_source: bool = False) -> np.ndarray:
    """The Airy front's local exponent of ``quantity`` at ``depth``: the same
    window as the data's, on the front's curve (``theory.front_curves``), for
    a flat source or the continuum's (``theory.continuum_source_power``)."""
    sigma = theory.continuum_source_power(scene.p) if continuum_source else 0.0
    d, a = _front_local_curve(scene, quantity, sigma)
    return np.interp(np.log(np.asarray(depth, float)), np.log(d), a, left=np.nan, right=np.nan)


def _at(depths, values, errs, target):
    """The value (and error) at the depth nearest ``target`` in log, if within a factor 1.3."""
    if len(depths) == 0:
        return math.nan, math.nan, math.nan
    i = int(np.argmin(np.abs(np.log(depths) - math.log(target))))
    if abs(math.log(depths[i] / target)) > math.log(1.3):
        return math.nan, math.nan, math.nan
    return float(depths[i]), float(values[i]), float(errs[i])


def decade_depths(grains: int) -> list[float]:
    top = grains * 0.8
    out = [x for x in (10, 30, 100, 300, 1000, 3000, 10000, 30000) if x <= top / 1.5]
    return out


def local_table(chains: dict, study: Study) -> list[dict]:
    """Local exponents at round depths, beside the saddle-point theory (Sec. III)
    and the Airy front."""
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        th = theory.weak_exponents(p)
        for q in QUANTITIES:
            d, a, e = local.local_exponents(*ch.series(q))
            for target in decade_depths(n):
                depth, val, err = _at(d, a, e, target)
                if not np.isfinite(val):
                    continue
                rows.append(_theories(ch.scene, q, depth, val, err, th))
            if len(a):   # the deepest estimate
                rows.append({**_theories(ch.scene, q, float(d[-1]), float(a[-1]), float(e[-1]), th),
                             "deepest": True})
    return rows


def _theories(scene, q, depth, val, err, th) -> dict:
    at = np.array([depth])
    return {"p": scene.p, "v_impulse": scene.v_impulse, "quantity": q, "depth": depth,
            "local_exponent": val, "stderr": err, "saddle_theory": th[q],
            "front_theory": float(front_local(scene, at, q)[0]),
            "front_source_theory": float(front_local(scene, at, q, continuum_source=True)[0])}


THEORIES = {"saddle_theory": "Sec. III", "front_theory": "the Airy front",
            "front_source_theory": "the Airy front with the continuum's source"}


def limit_rows(chains: dict) -> list[dict]:
    """Every long chain's local exponents extrapolated to infinite depth
    (``local.deep_limit``), beside Sec. III and the Airy front's two deep limits."""
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        flat = theory.front_exponents(p)
        source = theory.front_exponents(p, theory.continuum_source_power(p))
        for q in QUANTITIES:
            d, a, e = local.local_exponents(*ch.series(q))
            if not len(a):
                continue
            lim = local.deep_limit(d, a)
            rows.append({"p": p, "v_impulse": v, "quantity": q, "deepest_depth": float(d[-1]),
                         "deepest": float(a[-1]), **lim,
                         "saddle_theory": theory.weak_exponents(p)[q], "front_flat": flat[q],
                         "front_source": source[q]})
    return rows


LIMIT_COLUMNS = ["p", "v_impulse", "quantity", "deepest_depth", "deepest", "limit", "stderr",
                 "systematic", "lam", "points", "from_depth", "saddle_theory", "front_flat",
                 "front_source"]


def nonlinear_rows(chains: dict, study: Study) -> list[dict]:
    """Local exponents at the strong (1e-3) against the weak (1e-5) impulse."""
    rows = []
    strong, weak = max(study.impulses), min(study.impulses)
    for p in study.ps:
        a_ch = chains.get(("reference", p, strong, study.grains))
        b_ch = chains.get(("reference", p, weak, study.grains))
        if a_ch is None or b_ch is None or strong == weak:
            continue
        for q in QUANTITIES:
            da, aa, ea = local.local_exponents(*a_ch.series(q))
            db, ab, eb = local.local_exponents(*b_ch.series(q))
            if len(da) < 2 or len(db) < 2:
                continue
            common = da[(da >= db.min()) & (da <= db.max())]
            diff = aa[(da >= db.min()) & (da <= db.max())] - np.interp(np.log(common), np.log(db), ab)
            for lo in (10.0, 100.0, 1000.0):
                m = common >= lo
                if m.any():
                    k = int(np.argmax(np.abs(diff[m])))
                    rows.append({"p": p, "quantity": q, "from_depth": lo,
                                 "max_abs_difference": float(abs(diff[m][k])),
                                 "at_depth": float(common[m][k]), "points": int(m.sum())})
    return rows


def front_rows(chains: dict) -> list[dict]:
    """The Airy front's parameter-free numbers against every long chain's data:
    where the leading peak sits behind the travel time, in units of s; the rise
    time over s; the second-leading velocity peak over the leading one; the
    leading lobe's width over c s."""
    shape = theory.airy_shape()
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "reference":
            continue
        st = make_plan(ch.scene).statics
        f = theory.front_scales(st.overlaps, st.eta, st.mass, p)
        h = ch.peaks["depth"]
        idx = np.clip(h.astype(int) - 1, 0, len(f["h"]) - 1)
        s, tau = f["s"][idx], f["tau"][idx]
        with np.errstate(divide="ignore", invalid="ignore"):
            lag = (ch.peaks["t_peak"] - tau) / s
            rise = ch.peaks["rise_time"] / s
            ratio = ch.peaks["v_peak2"] / ch.peaks["v_peak"]
        wd, ww = ch.widths["depth"], ch.widths["width"]
        widx = np.clip(np.round(wd).astype(int) - 1, 0, len(f["h"]) - 1)
        with np.errstate(divide="ignore", invalid="ignore"):
            wratio = ww / (f["c"][widx] * f["s"][widx])
        for name, depth, values, predicted in (
                ("peak_lag", h, lag, -shape["first_max"]), ("rise", h, rise, shape["rise"]),
                ("peak_ratio", h, ratio, shape["peak_ratio"]), ("width", wd, wratio, shape["fwhm"])):
            for target in decade_depths(n) + [float(np.nanmax(depth)) if len(depth) else math.nan]:
                ok = np.isfinite(values) & (depth > 1)
                if not ok.any() or not np.isfinite(target):
                    continue
                dd, vv = depth[ok], values[ok]
                i = int(np.argmin(np.abs(np.log(dd) - math.log(target))))
                if abs(math.log(dd[i] / target)) > math.log(1.3):
                    continue
                rows.append({"p": p, "v_impulse": v, "measure": name, "depth": float(dd[i]),
                             "measured": float(vv[i]), "airy": predicted,
                             "ratio": float(vv[i] / predicted)})
    return rows


def _fit_or_nan(h, y, lo, hi):
    f = fits.fit(h, y, lo, hi)
    return (math.nan, math.nan) if f is None else (f["exponent"], f["stderr"])


def _matches(q, b, err) -> bool:
    target, sigma = PAPER[q]
    return bool(np.isfinite(b) and abs(b - target) <= MATCH_SIGMAS * math.hypot(sigma, err or 0.0))


def fit_range_rows(ch: Chain) -> list[dict]:
    """Every fit range [lo, hi] over the chain's probe depths (spanning at least
    MIN_SPAN, from grain 5): the four exponents the paper gives (displacement
    under each definition) and whether each reproduces the paper's number."""
    h = ch.peaks["depth"]
    grid = h[(h >= 5)]
    rows = []
    for lo in grid:
        for hi in grid[grid >= MIN_SPAN * lo]:
            row = {"lo": float(lo), "hi": float(hi)}
            for q in ("velocity", "width", "rise_time", "displacement"):
                b, e = _fit_or_nan(*ch.series(q), lo, hi)
                row[q], row[f"{q}_stderr"], row[f"{q}_match"] = b, e, _matches(q, b, e)
            for name in definitions.NAMES:
                b, e = _fit_or_nan(*ch.definition(name), lo, hi)
                row[f"displacement_{name}"] = b
                row[f"displacement_{name}_match"] = _matches("displacement", b, e)
            three = row["velocity_match"] and row["width_match"] and row["rise_time_match"]
            row["all_four"] = three and row["displacement_match"]
            row["all_four_any_definition"] = three and any(
                row[f"displacement_{n}_match"] for n in definitions.NAMES)
            rows.append(row)
    return rows


FIT_RANGE_COLUMNS = (["lo", "hi"] + [f"{q}{s}" for q in ("velocity", "width", "rise_time", "displacement")
                                     for s in ("", "_stderr", "_match")]
                     + [f"displacement_{n}{s}" for n in definitions.NAMES for s in ("", "_match")]
                     + ["all_four", "all_four_any_definition"])


def definition_rows(chains: dict, study: Study) -> list[dict]:
    """The displacement exponent under each definition of the peak: over the
    paper's range, over depth/24 to the deepest grain, and its drift."""
    lo_p, hi_p = paper_range()
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if p != 1.5:
            continue
        depth = float(np.nanmax(ch.peaks["depth"]))
        deep = (max(10.0, round(depth / 24.0)), depth)
        for name in definitions.NAMES:
            h, y = ch.definition(name)
            row = {"engine": engine, "grains": n, "v_impulse": v, "definition": name}
            for tag, (lo, hi) in (("paper_range", (lo_p, hi_p)), ("deep_range", deep)):
                f = fits.fit(h, y, lo, hi) if hi > lo else None
                row[f"{tag}_exponent"] = math.nan if f is None else f["exponent"]
                row[f"{tag}_stderr"] = math.nan if f is None else f["stderr"]
                row[f"{tag}_systematic"] = math.nan if f is None else f["systematic"]
                row[f"{tag}_drift"] = local.drift(h, y, lo, hi)["drift"]
            row["deep_range"] = f"{deep[0]:.0f}-{deep[1]:.0f}"
            rows.append(row)
    return rows


DEFINITION_COLUMNS = ["engine", "grains", "v_impulse", "definition"] + [
    f"{t}_{k}" for t in ("paper_range", "deep_range") for k in ("exponent", "stderr", "systematic",
                                                                  "drift")] + ["deep_range"]


def offset_rows(ch: Chain) -> list[dict]:
    """The paper's four exponents over its range with depth counted from
    another origin, h + h0 (contacts against grains, a half-grain centre)."""
    lo, hi = paper_range()
    rows = []
    for h0 in (-1.0, -0.5, 0.0, 0.5, 1.0):
        row = {"offset": h0}
        for q in ("velocity", "displacement", "width", "rise_time"):
            h, y = ch.series(q)
            f = fits.fit(np.asarray(h) + h0, y, lo + h0, hi + h0)
            row[q] = math.nan if f is None else f["exponent"]
        rows.append(row)
    return rows


def lammps_rows(chains: dict, study: Study) -> list[dict]:
    """LAMMPS's scenes: the cross-check and the exponents over the paper's range
    beside the long reference chain's over the same range."""
    lo, hi = paper_range()
    rows = []
    for (engine, p, v, n), ch in sorted(chains.items()):
        if engine != "lammps":
            continue
        cc = ch.record.crosscheck
        ref = chains.get(("reference", p, v, study.grains))
        depth = float(np.nanmax(ch.peaks["depth"]))
        top = min(hi, depth)
        row = {"p": p, "v_impulse": v, "grains": n, "status": ch.record.status,
               "max_rel_velocity_diff": cc.get("max_rel_velocity_diff"),
               "tolerance": cc.get("tolerance"), "resolution": cc.get("resolution"),
               "fit_lo": lo, "fit_hi": top}
        for q in ("velocity", "displacement"):
            row[f"{q}_lammps"] = _fit_or_nan(*ch.series(q), lo, top)[0]
            row[f"{q}_reference"] = _fit_or_nan(*ref.series(q), lo, top)[0] if ref else math.nan
        rows.append(row)
    return rows
