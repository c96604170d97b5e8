"""The paper's scenes: which runs make Figs. 1-4 and the crossover study."""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import sweep
from ...analysis import fits
from ...model import precision
from ...model.layout import layout
from ...model.plan import plan as make_plan
from ...model.scene import Scene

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
        return [resolvable(s) for s in {sweep.key(s): s for s in every}.values()]


def resolvable(scene: Scene) -> Scene:
    """``scene``, or the same scene with the reference engine alone where
    LAMMPS's cross-check is predicted not to resolve its tolerance (its
    rounding floor at the deepest probe beyond LAMMPS's share of the budget;
    ``model.precision.resolvable``): of the full plan, only p = 1.1 at
    v_i = 1e-3 (predicted 3.8e-5 against 3.5e-5). The reference is the more
    precise engine there, and the scene's record says it ran alone."""
    pl = make_plan(scene)
    return scene if precision.resolvable(pl, layout(pl)) else scene.replace(engine="reference")


FULL = Figures("full", grains=3000)
QUICK = Figures("quick", grains=1000)
CANONICAL_DECKS = {"weak": 1e-3, "intermediate": 1.0, "strong": 1e3}   # p = 3/2, Fig. 1


def figures_for(quick: bool = False, grains: int | None = None) -> Figures:
    """The scenes ``reproduce`` runs; ``grains`` replaces their chain length."""
    figures = QUICK if quick else FULL
    return figures if grains is None else dataclasses.replace(figures, grains=int(grains))
