"""A user's ``materials.toml``: entries that add to or override the built-in
materials (``model.materials``), each value parsed with its unit::

    [steel]                       # overrides the built-in steel
    young_modulus = "210 GPa"
    poisson = 0.29
    density = "7.80 g/cm^3"
    source = "supplier's data sheet"
"""

from __future__ import annotations

from pathlib import Path

from . import documents, quantities
from ..errors import InputError
from ..model.materials import BUILT_IN, Material

FIELDS = {"young_modulus": "pressure", "density": "density"}


def _number_or_quantity(name: str, value, dimension: str) -> float:
    if isinstance(value, bool):
        raise InputError(name, value, "expected a number with a unit")
    if isinstance(value, (int, float)):
        raise InputError(name, value, f"a material's {name.rsplit('.', 1)[-1]} needs a unit "
                                      f"(e.g. {'200 GPa' if dimension == 'pressure' else '7.8 g/cm^3'})")
    if not isinstance(value, str):
        raise InputError(name, value, "expected a number with a unit")
    return quantities.parse(name, value, dimension)


def from_fields(name: str, fields: dict, where: str) -> Material:
    """A material from ``young_modulus``, ``poisson``, ``density`` (strings with
    units, Poisson's ratio a number) and an optional ``source``; ``where`` names
    the place for errors (``materials.toml: [steel]``)."""
    known = {"young_modulus", "poisson", "density", "source"}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise InputError(f"{where}.{unknown[0]}", fields[unknown[0]],
                         f"expected one of {', '.join(sorted(known))}")
    missing = [k for k in ("young_modulus", "poisson", "density") if k not in fields]
    if missing:
        raise InputError(f"{where}.{missing[0]}", None, "is required for a material")
    values = {k: _number_or_quantity(f"{where}.{k}", fields[k], d) for k, d in FIELDS.items()}
    poisson = fields["poisson"]
    if isinstance(poisson, str):
        raise InputError(f"{where}.poisson", poisson, "expected a plain number inside (-1, 0.5)")
    try:
        return Material(name=name, poisson=poisson, source=str(fields.get("source", where)),
                        **values)
    except InputError as exc:
        field = exc.option.rsplit(".", 1)[-1]
        raise InputError(f"{where}.{field}", fields.get(field, exc.value), exc.allowed) from None


def load(path) -> dict[str, Material]:
    """The built-in materials with the entries of a ``materials.toml`` added or
    overriding (by name, case-insensitive)."""
    table = dict(BUILT_IN)
    if path is None:
        return table
    path = Path(path)
    doc = documents.read(path, "materials")
    for name, fields in doc.items():
        if not isinstance(fields, dict):
            raise InputError(f"materials.{name}", fields, "expected a table [name] of fields")
        key = name.strip().lower()
        table[key] = from_fields(key, fields, f"{path.name}: [{name}]")
    return table
