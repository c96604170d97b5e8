"""From what a user types (options or a scene file) to a Scene, units and materials included.

A bare number is in the paper's program units, as it always was. Once any
dimensional input carries a unit, or a material or a scene file's beads are
named, the scene is physical: every dimensional input must carry a unit (zero
needs none: ``gravity 0`` is the horizontal chain) or come from a material,
and the defaults are physical (gravity 9.81 m/s**2). Units are parsed by pint
(``units.parse``), each input checked for its dimension.

A scene file (TOML, ``load_file``) holds the same fields as the options, plus
the chain from the top::

    repeat = 1                     # the list of segments, repeated (dimers, trimers)
    gravity = "9.81 m/s^2"
    precompression = "0.5 N"       # a constant downward force on grain 1
    [[grains]]                     # one segment: count, diameter, and a material
    count = 30                     #   or young_modulus, poisson, density
    diameter = "8 mm"
    material = "steel"
    taper = 0.0                    # each grain (1 - taper) times the one above
    [impulse]
    velocity = "0.5 m/s"           # the top grain's velocity at t = 0
    [striker]                      # or: grain 0, touching grain 1 at zero overlap
    diameter = "12 mm"
    material = "tungsten carbide"
    velocity = "0.5 m/s"
    [floor]
    material = "brass"             # a flat of a material, or: rigid = true

Every field is checked the way its option is, and errors name the field (for
a scene file, the file and the field, ``chain.toml: grains[2].diameter``).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from . import materials as _materials
from .chain import HERTZ_P, Chain, Segment, Striker
from .scene import PHYSICAL_GRAVITY, PHYSICAL_IMPULSE, Scene
from .units import is_quantity, parse
from ..errors import InputError

# dimensional inputs and what they measure
DIMENSIONAL = {"mass": "mass", "diameter": "length", "eta": "hertz constant",
               "gravity": "acceleration", "v_impulse": "velocity", "timestep": "time",
               "duration": "time", "precompression": "force"}
ZERO_NEEDS_NO_UNIT = {"gravity", "v_impulse", "precompression"}
EXAMPLES = {"mass": "2 g", "diameter": "8 mm", "eta": "6.6e9 N/m^1.5", "gravity": "9.81 m/s^2",
            "v_impulse": "0.5 m/s", "timestep": "1 us", "duration": "2 ms",
            "precompression": "1 N"}
FROM_MATERIAL = ("mass", "eta")      # beads of a material: these follow from it
CHAIN_TABLES = ("grains", "impulse", "striker", "floor", "repeat", "materials")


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
    from .units import registry
    ureg = registry()
    try:
        q = ureg.Quantity(value)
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
        return Scene(**{k: number(k, v) for k, v in fields.items()})
    table = _materials.load(materials_file)
    p = number("p", fields.pop("p", HERTZ_P))
    chain = fields.pop("chain", None)
    name = fields.pop("material", None)
    floor = fields.pop("floor", None)
    values = {}
    for key, value in fields.items():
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
            bead = _materials.lookup(name, table)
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
    values.setdefault("v_impulse", PHYSICAL_IMPULSE)
    return Scene(units="si", p=p, **values)


def _floor(value, table, where: str):
    if value is None or (isinstance(value, str) and value.strip().lower() == "rigid"):
        return None
    return _materials.lookup(value, table, where)


# -- scene files -----------------------------------------------------------------

def load_file(path, overrides: dict | None = None, materials_file=None) -> Scene:
    """The Scene a TOML scene file describes; ``overrides`` (fields given beside
    it, e.g. on the command line) take precedence over the file's run fields."""
    path = Path(path)
    label = path.name
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as exc:
        raise InputError("scene", str(path), f"cannot be read ({exc.strerror})") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError("scene", str(path), f"is not valid TOML ({exc})") from None
    overrides = {k: v for k, v in (overrides or {}).items() if v is not None}
    for key in ("material", "diameter", "mass", "eta", "grains", "p", "floor"):
        if key in overrides and "grains" in doc:
            raise InputError(key, overrides[key], f"the scene file {label} describes the beads; "
                                                  "change them there")
    if "materials" in doc:
        materials_file = path.parent / str(doc["materials"])
    table = _materials.load(materials_file)
    fields = {k: v for k, v in doc.items() if k not in CHAIN_TABLES}
    known = set(Scene.__dataclass_fields__) - {"chain", "units"}
    for key in fields:
        if key not in known:
            raise InputError(f"{label}: {key}", fields[key],
                             f"unknown field; expected one of {', '.join(sorted(known | set(CHAIN_TABLES)))}")
    impulse = doc.get("impulse")
    if impulse is not None:
        if not isinstance(impulse, dict) or set(impulse) != {"velocity"}:
            raise InputError(f"{label}: impulse", impulse, "expected a table with velocity")
        if "v_impulse" in fields:
            raise InputError(f"{label}: impulse", impulse, "give v_impulse or [impulse], not both")
        fields["v_impulse"] = impulse["velocity"]
    fields.update(overrides)
    if "grains" not in doc:                   # a chain of equal grains in program or SI fields
        return _named(label, lambda: scene(fields, materials_file))
    fields = {k: v for k, v in fields.items() if k not in ("grains",)}
    chain = _chain(doc, table, label)
    if chain.striker is not None and "v_impulse" in fields:
        raise InputError(f"{label}: striker", "[striker]", "a striker carries the impulse; give "
                                                           "no [impulse] or v_impulse beside it")
    return _named(label, lambda: scene({**fields, "chain": chain}, materials_file))


def _named(label: str, make):
    """Errors of a file's fields name the file."""
    try:
        return make()
    except InputError as exc:
        if exc.option.startswith(label):
            raise
        raise InputError(f"{label}: {exc.option}", exc.value, exc.allowed) from None


def _material(spec: dict, table, where: str):
    if "material" in spec:
        extra = {"young_modulus", "poisson", "density"} & set(spec)
        if extra:
            raise InputError(f"{where}.{sorted(extra)[0]}", spec[sorted(extra)[0]],
                             "give a material or its properties, not both")
        return _materials.lookup(str(spec["material"]), table, f"{where}.material")
    props = {k: spec[k] for k in ("young_modulus", "poisson", "density", "source") if k in spec}
    return _materials.from_fields(where, props, where)


def _length(value, where: str) -> float:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        raise InputError(where, value, "a bead's diameter needs a unit, e.g. '8 mm'")
    return parse(where, value, "length")


def _chain(doc: dict, table, label: str) -> Chain:
    segments = doc["grains"]
    if not isinstance(segments, list) or not all(isinstance(s, dict) for s in segments):
        raise InputError(f"{label}: grains", segments, "expected [[grains]] tables")
    out = []
    for i, spec in enumerate(segments, start=1):
        where = f"{label}: grains[{i}]"
        known = {"count", "diameter", "material", "young_modulus", "poisson", "density", "source",
                 "taper"}
        unknown = sorted(set(spec) - known)
        if unknown:
            raise InputError(f"{where}.{unknown[0]}", spec[unknown[0]],
                             f"expected one of {', '.join(sorted(known))}")
        if "count" not in spec or "diameter" not in spec:
            raise InputError(f"{where}.{'count' if 'count' not in spec else 'diameter'}", None,
                             "is required for a segment")
        material = _material(spec, table, where)
        try:
            out.append(Segment(count=spec["count"], diameter=_length(spec["diameter"], f"{where}.diameter"),
                               material=material, taper=spec.get("taper", 0.0)))
        except InputError as exc:
            raise InputError(f"{where}.{exc.option.removeprefix('grains.')}", exc.value,
                             exc.allowed) from None
    striker = None
    if "striker" in doc:
        spec = doc["striker"]
        where = f"{label}: striker"
        for key in ("diameter", "velocity"):
            if key not in spec:
                raise InputError(f"{where}.{key}", None, "is required for a striker")
        velocity = number("velocity", spec["velocity"])
        if not isinstance(velocity, str):
            raise InputError(f"{where}.velocity", velocity, "a striker's velocity needs a unit, "
                                                           "e.g. '0.5 m/s'")
        try:
            striker = Striker(diameter=_length(spec["diameter"], f"{where}.diameter"),
                              material=_material(spec, table, where),
                              velocity=parse(f"{where}.velocity", velocity, "velocity"))
        except InputError as exc:
            if exc.option.startswith(label):
                raise
            raise InputError(f"{where}.{exc.option.removeprefix('striker.')}", exc.value,
                             exc.allowed) from None
    floor = None
    if "floor" in doc:
        spec = doc["floor"]
        where = f"{label}: floor"
        if not isinstance(spec, dict):
            raise InputError(where, spec, "expected a table: material = \"...\" or rigid = true")
        if spec.get("rigid") is True and len(spec) == 1:
            floor = None
        else:
            floor = _material({k: v for k, v in spec.items() if k != "rigid"}, table, where)
    repeat = doc.get("repeat", 1)
    try:
        return Chain(segments=tuple(out), repeat=repeat, striker=striker, floor=floor)
    except InputError as exc:
        raise InputError(f"{label}: {exc.option}", exc.value, exc.allowed) from None

