"""Quantities with units, parsed by pint, and the unit system a run computes in.

Inputs: a bare number is in the paper's program units (``PROGRAM``); a string
such as ``"8 mm"``, ``"0.5 m/s"`` or ``"200 GPa"`` is a physical quantity,
parsed by pint and converted to SI. ``parse(name, value, dimension)`` does
both and refuses, naming the input, an unknown unit or a unit of another
dimension.

Computing: every run is integrated in a unit system of its own (``Units``),
chosen so that its numbers look like the paper's (grain size 100, mass 1,
g = 1), where the integrators' absolute floors were measured. A program-unit
scene computes in the paper's units; a physical scene in units built on its
top grain (``for_chain``). Outputs of a physical scene are converted back to SI.
"""

from __future__ import annotations

import dataclasses
import functools
import math

from ..errors import InputError

_EXAMPLE = {"length": "8 mm", "velocity": "0.5 m/s", "pressure": "200 GPa", "density": "7.8 g/cm^3",
            "acceleration": "9.81 m/s^2", "force": "1 N", "time": "1 ms", "mass": "2 g"}
SI = {"length": "m", "mass": "kg", "time": "s", "velocity": "m/s", "acceleration": "m/s**2",
      "force": "N", "pressure": "Pa", "density": "kg/m**3", "hertz constant": "N/m**1.5"}


@functools.lru_cache(maxsize=1)
def registry():
    """The one pint registry (loading it takes a moment; only physical inputs need it)."""
    import pint
    return pint.UnitRegistry()


def is_quantity(value) -> bool:
    """A value given with a unit (a string that is not a bare number)."""
    if not isinstance(value, str):
        return False
    try:
        float(value)
    except ValueError:
        return True
    return False


def parse(name: str, value, dimension: str) -> float:
    """``value`` (a string with a unit) in SI, checked to measure ``dimension``."""
    import pint
    ureg = registry()
    try:
        q = ureg.Quantity(value)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError) as exc:
        raise InputError(name, value, f"expected a number, or a number with a unit "
                                      f"(unknown unit: {exc})") from None
    except Exception as exc:   # pint raises many kinds for text it cannot read
        raise InputError(name, value, f"expected a number, or a number with a unit, e.g. 8 mm "
                                      f"({exc})") from None
    if dimension == "dimensionless":
        return float(q.to("dimensionless").magnitude) if isinstance(q, ureg.Quantity) else float(q)
    if not isinstance(q, ureg.Quantity) or q.dimensionless:
        raise InputError(name, value, f"expected a {dimension} with its unit, e.g. "
                                      f"{_EXAMPLE.get(dimension, SI[dimension])}")
    if q.dimensionality != ureg.Quantity(1, SI[dimension]).dimensionality:
        raise InputError(name, value, f"expected a {dimension}, in {SI[dimension]} or any unit of "
                                      f"that dimension; {q.units:~} is {q.dimensionality}")
    magnitude = float(q.to(SI[dimension]).magnitude)
    if not math.isfinite(magnitude):
        raise InputError(name, value, "expected a finite number")
    return magnitude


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
