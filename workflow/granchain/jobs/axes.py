"""A sweep's axes as typed: values, ranges, and the scene-file fields ``--set`` reaches.

One axis is ``a,b,c``, ``lo:hi:n`` (n log-spaced values, lo and hi
included) or ``lo:hi:n:lin`` (evenly spaced). A value is a number in program
units, or a quantity with its unit (``"0.5 m/s"``, pint); a range's ends carry
the same kind of unit, and its values are written in the unit of ``lo``. The
scene is what checks a value's dimension, field by field, so a wrong one is
refused naming its field before anything runs. ``--set PATH=VALUES`` sets a
field of the scene file (``grains[2].diameter``, ``striker.velocity``,
``floor.material``, ``restitution``; segments counted from 1, as the file's
errors name them) to each of VALUES, which may also be words (materials).
"""

from __future__ import annotations

import copy
import math
import re

import numpy as np

from ..errors import InputError
from ..inputs.quantities import is_quantity, quantity, registry

SPACINGS = ("log", "lin")
_STEP = re.compile(r"^([A-Za-z_]\w*)(?:\[(\d+)\])?$")


def parse_axis(option: str, text: str, integer: bool = False, words: bool = False) -> list:
    """Values of one axis (see the module): numbers as floats (ints with
    ``integer``), quantities as strings pint reads back, and with ``words``
    any other word as it is (a material's name)."""
    text = str(text).strip()
    if ":" in text:
        values = _range(option, text, integer)
    else:
        values = [_value(option, t.strip(), text, words) for t in text.split(",") if t.strip()]
        if not values:
            raise InputError(option, text, "expected at least one value: a,b,c or lo:hi:n")
        if integer:
            if any(isinstance(v, str) or v != int(v) for v in values):
                raise InputError(option, text, "expected whole numbers")
            values = [int(v) for v in values]
    return list(dict.fromkeys(values))


def _value(option: str, item: str, text: str, words: bool):
    try:
        x = float(item)
    except ValueError:
        if is_quantity(item) and _quantity(item) is not None:
            return item
        if words:
            return {"true": True, "false": False}.get(item, item)
        raise InputError(option, text, "expected numbers or quantities with a unit: a,b,c or "
                                       "lo:hi:n (log-spaced) or lo:hi:n:lin") from None
    if not math.isfinite(x):
        raise InputError(option, text, "expected finite numbers")
    return x


def _quantity(item: str):
    """The pint quantity ``item`` denotes, or None if it is none."""
    try:
        q = quantity(item)
    except Exception:
        return None
    return q if isinstance(q, registry().Quantity) and not q.dimensionless else None


def _range(option: str, text: str, integer: bool) -> list:
    parts = [p.strip() for p in text.split(":")]
    if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] not in SPACINGS):
        raise InputError(option, text, "a range is lo:hi:n (log-spaced) or lo:hi:n:lin")
    spacing = parts[3] if len(parts) == 4 else "log"
    try:
        n = float(parts[2])
    except ValueError:
        n = math.nan
    if not (math.isfinite(n) and n == int(n) and n >= 1):
        raise InputError(option, text, "n in lo:hi:n must be a whole number >= 1")
    lo, hi, unit = _ends(option, text, parts[0], parts[1])
    if spacing == "log" and not (lo > 0 and hi > 0):
        raise InputError(option, text, "a log-spaced range needs lo > 0 and hi > 0 "
                                       "(lo:hi:n:lin spaces evenly)")
    values = (np.geomspace if spacing == "log" else np.linspace)(lo, hi, int(n))
    if integer:
        if unit is not None:
            raise InputError(option, text, "expected whole numbers")
        return [int(round(v)) for v in values]     # a range lands on the nearest ones
    return [float(v) if unit is None else f"{float(v)!r} {unit}" for v in values]


def _ends(option: str, text: str, lo_text: str, hi_text: str):
    """A range's ends as magnitudes in lo's unit, and that unit (None: numbers)."""
    try:
        return _finite(option, text, float(lo_text)), _finite(option, text, float(hi_text)), None
    except ValueError:
        pass
    lo, hi = _quantity(lo_text), _quantity(hi_text)
    if lo is None or hi is None:
        raise InputError(option, text, "a range's ends are both numbers or both quantities "
                                       "with a unit, e.g. 0.05 m/s:2 m/s:12")
    if lo.dimensionality != hi.dimensionality:
        raise InputError(option, text, f"a range's ends measure one thing; {lo.units:~} and "
                                       f"{hi.units:~} do not")
    return (_finite(option, text, float(lo.magnitude)),
            _finite(option, text, float(hi.to(lo.units).magnitude)), str(lo.units))


def _finite(option: str, text: str, x: float) -> float:
    if not math.isfinite(x):
        raise InputError(option, text, "expected finite numbers")
    return x


# -- --set PATH=VALUES ---------------------------------------------------------------

def parse_set(text: str) -> tuple[tuple, list]:
    """``PATH=VALUES`` of ``--set``: the path as (name, index or None) steps,
    and the values (``parse_axis`` with words)."""
    path, sep, values = str(text).partition("=")
    if not sep or not path.strip() or not values.strip():
        raise InputError("--set", text, "expected PATH=VALUES, e.g. grains[2].diameter=4 mm:8 mm:9")
    return parse_path("--set", path, text), parse_axis(f"--set {path.strip()}", values, words=True)


def parse_path(option: str, path: str, text: str | None = None) -> tuple:
    """A scene file's field as (name, index or None) steps (``grains[2].diameter``:
    segments counted from 1); InputError naming ``option`` otherwise."""
    steps = []
    for part in str(path).strip().split("."):
        m = _STEP.match(part.strip())
        if m is None:
            raise InputError(option, path if text is None else text,
                             "a path is fields joined by dots, a list's entry counted from 1: "
                             "grains[2].diameter, striker.velocity")
        steps.append((m.group(1), None if m.group(2) is None else int(m.group(2))))
    return tuple(steps)


def path_text(steps: tuple) -> str:
    return ".".join(name if i is None else f"{name}[{i}]" for name, i in steps)


def apply(doc: dict, steps: tuple, value, label: str) -> dict:
    """A copy of the scene file's document ``doc`` with the field at ``steps``
    set to ``value``; InputError naming the path if the file has no such place
    (a field may be new, a table or a segment may not)."""
    out = copy.deepcopy(doc)
    here = out
    for depth, (name, index) in enumerate(steps):
        last = depth == len(steps) - 1
        where = f"{label}: {path_text(steps[:depth + 1])}"
        if not isinstance(here, dict):
            raise InputError("--set", path_text(steps), f"{where}: no such field")
        if index is None:
            if last:
                here[name] = value
            else:
                if name not in here or not isinstance(here[name], dict):
                    raise InputError("--set", path_text(steps),
                                     f"{where}: the scene file has no table {name}")
                here = here[name]
            continue
        entries = here.get(name)
        if not isinstance(entries, list) or not 1 <= index <= len(entries):
            count = len(entries) if isinstance(entries, list) else 0
            raise InputError("--set", path_text(steps), f"{where}: the scene file has {count} "
                                                        f"[[{name}]] entries, counted from 1")
        if last:
            entries[index - 1] = value
        else:
            here = entries[index - 1]
    return out

