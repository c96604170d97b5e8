"""The work-precision grid: every knob of a run varied alone from the scene's
choice, each configuration's error against the converged solution."""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from ...analysis import fits, observables
from ...engines import registry
from ...engines.lammps.style import TAILORED, Style
from ...model.layout import layout
from ...model.plan import Plan, plan as make_plan
from ...model.scene import Scene

SCENES = {
    "weak": dict(grains=1000),
    "strong": dict(grains=1000, v_impulse=1e3),
    "p1.2": dict(grains=1000, p=1.2),
    "p2.0": dict(grains=1000, p=2.0),
    "default": dict(),
}
SMOKE_SCENES = {"weak": dict(grains=150), "strong": dict(grains=150, v_impulse=1e3)}
SMOKE_CONVERGED = 1e-6
CONVERGED = 1e-8           # converged: the peaks move less than this under a halved step
CONVERGED_SAMPLES = 256    # samples per period in the converged solution (sampling error ~5e-9)
EXPONENTS = ("velocity", "displacement", "speed", "rise_time")


@dataclasses.dataclass(frozen=True)
class Config:
    """One point of the grid: an engine (by its name in ``registry.ENGINES``) and
    what differs from the scene's own choice."""

    label: str
    engine: str = "lammps"
    changes: tuple = ()                    # Scene.replace(**dict(changes))
    style: Style = TAILORED

    def plan(self, base: Scene) -> Plan:
        return make_plan(base.replace(**dict(self.changes)))

    @property
    def family(self) -> str:
        """``lammps`` or ``reference`` (the in-house integrator)."""
        return "lammps" if self.engine == "lammps" else "reference"

    def settings(self, plan: Plan) -> dict:
        s = plan.scene
        out = {"timestep": plan.dt, "sample_every": plan.budget.sample_every}
        if self.engine == "lammps":
            out.update(pair=s.pair, table_style=s.table_style, table_spacing=s.table_spacing,
                       table_length=layout(plan).table_length, compact_deck=s.compact_deck)
        else:
            out.update(scheme=self.engine)
        return out


def configs(scene: Scene, smoke: bool = False) -> list[Config]:
    """The grid for one scene: each knob varied alone from the scene's choice."""
    pl = make_plan(scene)
    dt, n = pl.dt, layout(pl).table_length
    tab = lambda style, spacing, k: Config(   # noqa: E731
        f"table {style} {spacing} x{k:g}", changes=(("table_style", style), ("table_spacing", spacing),
                                                   ("table_points", max(100, round(n * k)))))
    out = [Config("tailored")]
    if smoke:
        return out + [tab("linear", "rsq", 1), Config("step x2", changes=(("timestep", 2 * dt),)),
                      Config("reference verlet", "verlet"),
                      Config("reference yoshida4 x4", "yoshida4", (("timestep", 4 * dt),)),
                      Config("reference gear3 x2", "gear3", (("timestep", 2 * dt),))]
    out += [tab("spline", "rsq", k) for k in (1 / 16, 1 / 4, 4)]
    out += [tab("linear", "rsq", k) for k in (1, 4, 16)]
    out += [tab("spline", "r", k) for k in (1, 4)]
    out += [Config("lepton", changes=(("pair", "lepton"),))]
    out += [Config(f"step x{k:g}", changes=(("timestep", k * dt),)) for k in (2, 0.5, 0.25)
            if k * dt < pl.bounds.stability_limit]
    out += [Config(f"samples {k:g}/period", changes=(("samples_per_period", k),)) for k in (16, 24, 64)]
    out += [Config("literal geometry", changes=(("compact_deck", False),))]
    out += [Config(f"reference verlet x{k:g}", "verlet", (("timestep", k * dt),)) for k in (1, 0.5)]
    out += [Config(f"reference yoshida4 x{k:g}", "yoshida4", (("timestep", k * dt),))
            for k in (1, 2, 4)]
    out += [Config(f"reference gear3 x{k:g}", "gear3", (("timestep", k * dt),)) for k in (1, 2)]
    return out


def peaks_of(traj, plan: Plan):
    return observables.measure_probes(traj.time, traj.grain, traj.velocity, traj.displacement,
                                      plan.scene.v_impulse)


def run_config(base: Scene, config: Config, work: Path, repeats: int):
    """(plan, best wall time, atom-steps, peaks) of one configuration."""
    plan = config.plan(base)
    engine = registry.get(config.engine)
    runs = [engine.run(plan, work / "run", config.style) for _ in range(repeats)]
    res = runs[-1]
    return plan, min(r.wall_s for r in runs), res.atom_steps, peaks_of(res.trajectory, plan)


@dataclasses.dataclass
class Converged:
    peaks: observables.Peaks
    exponents: dict
    timestep: float
    change: float               # largest relative change of the peaks at the last halving
    wall_s: float


def _exponents(peaks, plan: Plan) -> dict:
    fitted = fits.fit_peaks(peaks, plan)
    return {q: (None if fitted[q] is None else fitted[q]["exponent"]) for q in EXPONENTS}


def _peak_change(a, b) -> float:
    ok = np.isfinite(a.v_peak) & np.isfinite(b.v_peak) & (a.grain > 1)
    dv = np.abs(a.v_peak[ok] / b.v_peak[ok] - 1.0)
    dt = np.abs(a.t_arrival[ok] / b.t_arrival[ok] - 1.0)
    return float(max(dv.max(initial=0.0), dt.max(initial=0.0)))


def converge(scene: Scene, progress=lambda m: None, max_halvings: int = 6,
             threshold: float = CONVERGED) -> Converged:
    """Halve the fourth-order step from the scene's own until the peaks stop changing."""
    t0 = time.perf_counter()
    base = make_plan(scene)
    dt = base.dt
    last = None
    for _ in range(max_halvings):
        pl = make_plan(scene.replace(timestep=dt, samples_per_period=CONVERGED_SAMPLES))
        pk = peaks_of(registry.get("yoshida4").run(pl).trajectory, pl)
        if last is not None:
            change = _peak_change(pk, last)
            progress(f"  converging: step {dt:.3g}, peaks change {change:.1e}")
            if change < threshold:
                return Converged(pk, _exponents(pk, base), dt, change, time.perf_counter() - t0)
        last = pk
        dt /= 2.0
    return Converged(last, _exponents(last, base), 2 * dt, change, time.perf_counter() - t0)


def errors(peaks, plan: Plan, conv: Converged) -> dict:
    """Largest relative error of the leading peak and arrival over the probes the
    signal reaches (grain 1 excepted: its peak is the impulse), and of the
    exponents (absolute)."""
    ok = np.isfinite(conv.peaks.v_peak) & (conv.peaks.grain > 1)
    with np.errstate(invalid="ignore", divide="ignore"):
        ev = np.abs(peaks.v_peak[ok] / conv.peaks.v_peak[ok] - 1.0)
        et = np.abs(peaks.t_arrival[ok] / conv.peaks.t_arrival[ok] - 1.0)
    missing = int(np.sum(~np.isfinite(ev)))
    ours = _exponents(peaks, plan)
    de = [abs(ours[q] - conv.exponents[q]) for q in EXPONENTS
          if ours[q] is not None and conv.exponents[q] is not None]
    return {"v_peak": float(np.nanmax(ev)) if missing == 0 else math.inf,
            "t_arrival": float(np.nanmax(et)) if missing == 0 else math.inf,
            "exponent": float(max(de)) if de else math.inf,
            "worst_grain": int(conv.peaks.grain[ok][np.nanargmax(ev)]) if missing == 0 else None}
