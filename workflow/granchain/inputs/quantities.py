"""Quantities with units, parsed by pint: what a user types, in SI.

A bare number is in the paper's program units; a string such as ``"8 mm"``,
``"0.5 m/s"`` or ``"200 GPa"`` is a physical quantity, parsed by pint and
converted to SI. ``parse(name, value, dimension)`` does both and refuses,
naming the input, an unknown unit or a unit of another dimension.
"""

from __future__ import annotations

import functools
import math
import re

from ..errors import InputError

_EXAMPLE = {"length": "8 mm", "velocity": "0.5 m/s", "pressure": "200 GPa", "density": "7.8 g/cm^3",
            "acceleration": "9.81 m/s^2", "force": "1 N", "time": "1 ms", "mass": "2 g",
            "frequency": "10 kHz"}
SI = {"length": "m", "mass": "kg", "time": "s", "velocity": "m/s", "acceleration": "m/s**2",
      "force": "N", "pressure": "Pa", "density": "kg/m**3", "hertz constant": "N/m**1.5",
      "frequency": "Hz"}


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
    """``value`` (a string with a unit) in SI, checked to measure ``dimension``
    (each text parsed once per process: a sweep gives the same ones to every scene)."""
    return (_parse if isinstance(value, str) else _parse.__wrapped__)(name, value, dimension)


# an integer exponent, written as a float: pint raises ints to int powers exactly, so that
# ``9**9**9 m`` would build an integer of 370 million digits before any check could refuse it
_INT_POWER = re.compile(r"(\*\*|\^)([\s(+-]*)(\d+)(?![\w.])")


def quantity(text):
    """The pint quantity (or number) ``text`` denotes, its integer exponents
    read as floats (``_INT_POWER``): every text a user gives is read through here."""
    return registry().Quantity(_INT_POWER.sub(r"\1\2\3.0", text) if isinstance(text, str) else text)


@functools.lru_cache(maxsize=4096)
def _parse(name: str, value, dimension: str) -> float:
    import pint
    ureg = registry()
    try:
        q = quantity(value)
    except (pint.errors.UndefinedUnitError, pint.errors.DefinitionSyntaxError) as exc:
        raise InputError(name, value, f"expected a number, or a number with a unit "
                                      f"(unknown unit: {exc})") from None
    except OverflowError:
        raise InputError(name, value, TOO_LARGE) from None
    except Exception as exc:   # pint raises many kinds for text it cannot read
        raise InputError(name, value, f"expected a number, or a number with a unit, e.g. 8 mm "
                                      f"({exc})") from None
    if dimension == "dimensionless":
        return _real(name, value, lambda: q.to("dimensionless").magnitude
                     if isinstance(q, ureg.Quantity) else q)
    if not isinstance(q, ureg.Quantity) or q.dimensionless:
        raise InputError(name, value, f"expected a {dimension} with its unit, e.g. "
                                      f"{_EXAMPLE.get(dimension, SI[dimension])}")
    if q.dimensionality != ureg.Quantity(1, SI[dimension]).dimensionality:
        raise InputError(name, value, f"expected a {dimension}, in {SI[dimension]} or any unit of "
                                      f"that dimension; {q.units:~} is {q.dimensionality}")
    magnitude = _real(name, value, lambda: q.to(SI[dimension]).magnitude)
    if not math.isfinite(magnitude):
        raise InputError(name, value, "expected a finite number")
    return magnitude


TOO_LARGE = "expected a number of magnitude below 1.8e308"


def _real(name: str, value, magnitude) -> float:
    """``magnitude()`` as a float: an integer beyond a double's range, or a complex
    number (a fractional power of a negative one), refused as ``value``."""
    try:
        return float(magnitude())
    except OverflowError:
        raise InputError(name, value, TOO_LARGE) from None
    except TypeError:
        raise InputError(name, value, "expected a real number") from None
