"""From what a user types (options or a scene file) to a Scene, units and materials included.

A bare number is in the paper's program units, as it always was. Once any
dimensional input carries a unit, or a material or a scene file's beads are
named, the scene is physical: every dimensional input must carry a unit (zero
needs none: ``gravity 0`` is the horizontal chain) or come from a material,
and the defaults are physical (gravity 9.81 m/s**2). Units are parsed by pint
(``inputs.quantities.parse``), each input checked for its dimension.
"""

from __future__ import annotations

import math

from . import materials as _materials
from .quantities import is_quantity, parse
from ..errors import InputError
from ..model import materials as _builtin
from ..model.chain import HERTZ_P, Chain, Segment
from ..model.scene import PHYSICAL_GRAVITY, PHYSICAL_IMPULSE, Scene


# dimensional inputs and what they measure
DIMENSIONAL = {"mass": "mass", "diameter": "length", "eta": "hertz constant",
               "gravity": "acceleration", "v_impulse": "velocity", "timestep": "time",
               "duration": "time", "precompression": "force", "dissipation_time": "time"}
ZERO_NEEDS_NO_UNIT = {"gravity", "v_impulse", "precompression", "dissipation_time"}
EXAMPLES = {"mass": "2 g", "diameter": "8 mm", "eta": "6.6e9 N/m^1.5", "gravity": "9.81 m/s^2",
            "v_impulse": "0.5 m/s", "timestep": "1 us", "duration": "2 ms",
            "precompression": "1 N", "dissipation_time": "0.5 us"}
FROM_MATERIAL = ("mass", "eta")      # beads of a material: these follow from it


def number(name: str, text):
    """A bare number (int when it is one) or the text itself, when it has a unit."""
    if not isinstance(text, str):
        return text
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        return text
    if math.isinf(value) and "inf" not in text.lower():
        raise InputError(name, text, "expected a number of magnitude below 1.8e308")
    return value


def _eta(name: str, value, p: float) -> float:
    """eta of F = eta delta**p, in N/m**p."""
    from .quantities import TOO_LARGE, quantity, registry
    ureg = registry()
    try:
        q = quantity(value)
    except OverflowError:
        raise InputError(name, value, TOO_LARGE) from None
    except Exception as exc:
        raise InputError(name, value, f"expected a number, or a number with a unit "
                                      f"(unknown unit: {exc})") from None
    target = ureg.Quantity(1, f"N / m ** {p}")
    if not isinstance(q, ureg.Quantity) or q.dimensionality != target.dimensionality:
        raise InputError(name, value, f"expected a contact constant in N/m^{p:g} (F = eta delta^p)")
    return float(q.to(target.units).magnitude)


def physical_value(name: str, value, p: float = HERTZ_P) -> float:
    """A dimensional input of a physical scene, in SI; a bare number is refused
    (zero apart, where zero needs no unit)."""
    value = number(name, value)
    if isinstance(value, bool):
        raise InputError(name, value, "expected a number with a unit")
    if isinstance(value, (int, float)):
        if value == 0 and name in ZERO_NEEDS_NO_UNIT:
            return 0.0
        raise InputError(name, value, f"a physical scene needs a unit here, e.g. {EXAMPLES[name]!r} "
                                      "(a bare number is in program units)")
    if not isinstance(value, str):
        raise InputError(name, value, "expected a number with a unit")
    if name == "eta":
        return _eta(name, value, p)
    return parse(name, value, DIMENSIONAL[name])


def is_physical(fields: dict) -> bool:
    return (any(is_quantity(fields.get(k)) for k in DIMENSIONAL)
            or fields.get("material") is not None or fields.get("chain") is not None)


def scene(fields: dict, materials_file=None) -> Scene:
    """The Scene of ``fields`` (options by field name, None for not given; numbers
    or text): program units, or physical (see the module). ``material``,
    ``floor`` and ``chain`` (a Chain) describe beads."""
    fields = {k: v for k, v in fields.items() if v is not None}
    auto = fields.get("grains") == "auto"     # the chain just long enough for the depth
    if auto:
        fields["grains"] = None
    if not is_physical(fields):
        for extra in ("material", "floor"):
            if extra in fields:
                raise InputError(extra, fields[extra], "names a material: give --material too")
        if fields.get("drive") is not None:
            fields.setdefault("v_impulse", 0.0)     # the drive carries the signal
        return Scene(**{k: number(k, v) for k, v in fields.items()})
    table = _materials.load(materials_file)
    p = number("p", fields.pop("p", HERTZ_P))
    chain = fields.pop("chain", None)
    name = fields.pop("material", None)
    floor = fields.pop("floor", None)
    values = {}
    # texts first: one that is no quantity is the culprit, not the bare numbers beside it
    for key, value in sorted(fields.items(), key=lambda kv: not isinstance(kv[1], str)):
        values[key] = physical_value(key, value, p) if key in DIMENSIONAL else number(key, value)
    if name is not None or chain is not None:
        for key in FROM_MATERIAL:
            if key in values:
                raise InputError(key, fields[key], "beads of a material have the mass and contact "
                                                   "of their size and material; give neither")
        if p != HERTZ_P:
            raise InputError("p", p, "beads touch by Hertz's law, p = 1.5")
        if chain is None:
            if "diameter" not in values:
                raise InputError("diameter", None, "beads of a material need a diameter, e.g. '8 mm'")
            count = values.pop("grains", None)
            if count is None or isinstance(count, str) or auto:
                raise InputError("grains", count, "beads of a material need a number of grains")
            bead = _builtin.lookup(name, table)
            try:
                segment = Segment(count=count, diameter=values.pop("diameter"), material=bead)
            except InputError as exc:
                raise InputError(exc.option.removeprefix("grains."), exc.value, exc.allowed) from None
            chain = Chain(segments=(segment,), floor=_floor(floor, table, "floor"))
        return Scene.beads(chain, **values)
    for key in ("mass", "diameter", "eta"):
        if key not in values:
            raise InputError(key, None, f"a physical scene without a material needs --{key} with "
                                        f"a unit, e.g. {EXAMPLES[key]!r}")
    values.setdefault("gravity", PHYSICAL_GRAVITY)
    values.setdefault("v_impulse", 0.0 if values.get("drive") is not None else PHYSICAL_IMPULSE)
    return Scene(units="si", p=p, **values)


def _floor(value, table, where: str):
    if value is None or (isinstance(value, str) and value.strip().lower() == "rigid"):
        return None
    return _builtin.lookup(value, table, where)
