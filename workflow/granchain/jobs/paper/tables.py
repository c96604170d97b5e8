"""The paper's tables: every stored scene's exponents, the crossover depths and
their scaling, as rows (``exponents.csv``, ``crossover.csv``)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .scenes import CROSSOVER_MIN_DEPTH, QUANTITIES, Figures
from .. import sweep
from ... import record, store
from ...analysis import crossover, fits, local, observables, series
from ...model import theory
from ...model.scene import Scene

EXPONENT_COLUMNS = ["p", "v_impulse", "grains"] + [
    f"{q}{suffix}" for q in QUANTITIES
    for suffix in ("", "_stderr", "_systematic", "_drift", "_theory_weak")]
CROSSOVER_COLUMNS = ["p", "v_impulse", "crossover_depth", "predicted_scale"]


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
        out = {}
        for q in QUANTITIES:
            rng = (self.exponents.get(q) or {}).get("fit_range")
            out[q] = (math.nan if not rng
                      else local.drift(pk["depth"], pk[series.COLUMNS[q]], *rng)["drift"])
        return out

    def snapshots(self):
        with np.load(self.folder / "snapshots.npz") as z:
            return z["time"], z["velocity"]


def load(out: Path, scenes: list[Scene]) -> dict[str, Stored]:
    """Every finished scene of ``scenes`` stored under ``out``, by key."""
    found = {}
    for s in scenes:
        k = sweep.key(s)
        folder = out / "scenes" / k
        rec = sweep.finished(folder)
        if rec is not None:
            found[k] = Stored(s, folder, rec)
    return found


def get(stored, scene) -> Stored | None:
    """The stored run of ``scene``, if there is one."""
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
        st = get(stored, s)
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
