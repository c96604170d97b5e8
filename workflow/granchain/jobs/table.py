"""A sweep's index as a table: what ``granchain.sweep`` returns and what
``granchain sweep plot`` draws from.

``read(out)`` reads ``OUT/sweep.csv`` (one row per scene: key, status, the
varying inputs, the measures, the exponents; see docs/sweeps.md) with the
units ``sweep.json`` records. A cell is a float where the column is numeric,
NaN where it is empty (not measured), else its text.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from .. import store
from ..errors import InputError

TEXT = ("key", "status")     # columns that are words, whatever they hold


@dataclasses.dataclass(frozen=True)
class Table:
    """The index of the sweep folder ``out``: ``rows`` (dicts, one per scene),
    ``columns`` (their names, in the CSV's order) and ``units`` (by column, SI)."""

    out: Path
    columns: tuple
    rows: tuple
    units: dict

    def __len__(self) -> int:
        return len(self.rows)

    def __getitem__(self, name: str) -> np.ndarray:
        """The column ``name``: floats (NaN where not measured), or its words."""
        if name not in self.columns:
            raise KeyError(f"{name!r}: the index's columns are {', '.join(self.columns)}")
        values = [r[name] for r in self.rows]
        return np.array(values, dtype=object if name in TEXT or any(
            isinstance(v, str) for v in values) else float)

    def column(self, name: str) -> str:
        """The column ``name`` names: itself, or the one it names without its
        unit (``v_impulse`` for ``v_impulse_m_s``); InputError otherwise."""
        if name in self.columns:
            return name
        found = [c for c in self.columns if c.startswith(name + "_") and c[len(name) + 1:] in
                 {u.replace("**", "").replace("/", "_") for u in self.units.values()}]
        if len(found) == 1:
            return found[0]
        raise InputError("plot", name, f"expected a column of the sweep's index: "
                                       f"{', '.join(c for c in self.columns if c not in TEXT)}")

    def plot(self, spec: str) -> Path:
        """Draw ``X:Y`` or ``X:Y:BY`` (``parse_plot``) of the scenes that passed
        into ``OUT/plot_Y_vs_X[_by_BY].png``, written whole; returns its path."""
        from .. import plots
        x, y, by = (None if c is None else self.column(c) for c in parse_plot(spec))
        ok = self.ok
        path = self.out / (f"plot_{y}_vs_{x}" + (f"_by_{by}" if by else "") + ".png")
        ax = plots.sweep_curves(ok[x], ok[y], None if by is None else ok[by], (x, y, by),
                                self.units)
        plots.publish(path, lambda tmp: plots.save(ax, tmp))
        return path

    @property
    def ok(self) -> "Table":
        """The scenes that passed."""
        return dataclasses.replace(self, rows=tuple(r for r in self.rows if r["status"] == "ok"))


def parse_plot(spec: str) -> tuple:
    """``X:Y`` or ``X:Y:BY``: the columns of a plot (BY: one curve per value), or
    InputError naming ``--plot``."""
    parts = str(spec).split(":")
    if len(parts) not in (2, 3) or not all(parts):
        raise InputError("plot", spec, "expected X:Y or X:Y:BY, columns of the sweep's index "
                                       "(e.g. v_impulse:pulse_speed:precompression)")
    return (*parts, None) if len(parts) == 2 else tuple(parts)


def check_plot(spec: str, columns, units) -> None:
    """Refuse, before a sweep runs, a plot naming a column its index will not have."""
    table = Table(Path("sweep"), tuple(columns), (), dict(units))
    for name in parse_plot(spec):
        if name is not None:
            table.column(name)


def _cell(name: str, text: str):
    if name in TEXT:
        return text
    if text == "":
        return math.nan
    try:
        return float(text)
    except ValueError:
        return text


def read(out) -> Table:
    """The index of the sweep folder ``out`` (InputError if it has none)."""
    out = Path(out)
    try:
        rows = store.read_csv_rows(out / "sweep.csv")
        head = open(out / "sweep.csv").readline().rstrip("\n").split(",")
    except (OSError, ValueError) as exc:
        raise InputError("out", str(out), f"is no sweep folder with an index (sweep.csv: {exc})")
    try:
        units = json.loads((out / "sweep.json").read_text()).get("units", {})
    except (OSError, ValueError):
        units = {}
    return Table(out, tuple(head), tuple({k: _cell(k, v) for k, v in r.items()} for r in rows),
                 units)
