"""The unit system a run computes in.

Inputs with units are parsed by ``inputs.quantities``. Computing: every run is integrated in a unit system of its own (``Units``),
chosen so that its numbers look like the paper's (grain size 100, mass 1,
g = 1), where the integrators' absolute floors were measured. A program-unit
scene computes in the paper's units; a physical scene in units built on its
top grain (``for_chain``). Outputs of a physical scene are converted back to SI.
"""

from __future__ import annotations

import dataclasses
import math

@dataclasses.dataclass(frozen=True)
class Units:
    """A unit system: its unit of length, mass and time in SI (m, kg, s), and
    ``system``: ``program`` (outputs stay in these units) or ``si`` (outputs in SI)."""

    length: float
    mass: float
    time: float
    system: str = "program"

    @property
    def velocity(self) -> float:
        return self.length / self.time

    @property
    def force(self) -> float:
        return self.mass * self.length / self.time ** 2

    @property
    def acceleration(self) -> float:
        return self.length / self.time ** 2

    def scale_p(self, p: float) -> float:
        """Unit of eta in F = eta delta**p: force / length**p."""
        return self.force / self.length ** p

    def record(self) -> dict:
        return {"system": self.system, "length_m": self.length, "mass_kg": self.mass,
                "time_s": self.time}


# the paper's program units: 1e-5 m, 2.36e-5 kg, 1.0102e-3 s, so that g = 1
PROGRAM = Units(length=1e-5, mass=2.36e-5, time=1.0102e-3, system="program")
PROGRAM_DIAMETER = 100.0      # a physical chain's top grain is 100 length units across
PAPER_ETA = 5657.0            # the horizontal chain's time unit makes the top contact this stiff


def for_chain(diameter: float, mass: float, gravity: float, eta: float, p: float = 1.5) -> Units:
    """The units a physical chain computes in (SI inputs): length ``diameter /
    100``, mass ``mass`` (the top grain's), and time ``sqrt(length / gravity)``
    (so g = 1, as in the paper), or, without gravity, the time that makes the top
    contact's constant ``eta`` (of F = eta delta**p) equal the paper's 5657."""
    length = diameter / PROGRAM_DIAMETER
    if gravity > 0.0:
        time = math.sqrt(length / gravity)
    else:
        time = math.sqrt(PAPER_ETA * mass * length ** (1.0 - p) / eta)
    return Units(length=length, mass=mass, time=time, system="si")
