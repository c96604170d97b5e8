"""LAMMPS input for a plan, as text made by pure functions.

``build(plan)`` returns every file of a standalone deck (input script, data
file, contact table, snapshot schedule) as ``{name: text}``; ``write(plan,
folder)`` is the one place a deck is written to disk. Nothing else here does
I/O or needs LAMMPS; the same text is written beside a run's outputs and runs
unchanged with ``lmp -in in.granchain`` from that folder. A session is fed the
same script with its files named by absolute path (``script(plan, folder)``),
so that LAMMPS never depends on the process's working directory. The deck's
geometry (a contact distance shorter than the diameter, atom types cycled
down the chain) and its table's knots are the layout's (``model.layout``).

By part: ``script`` (the input script), ``data`` (the data file), ``table``
(the contact table), ``granular`` (the same chain in LAMMPS's own Hertz
contact), ``readback`` (a deck parsed back, for tests).
"""

from __future__ import annotations

from pathlib import Path

from . import granular
from .data import data_text
from .names import DATA, INPUT, TABLE
from .script import input_text, schedule_files
from .style import TAILORED, Style
from .table import table_text
from ...model.layout import Layout, layout
from ...model.plan import Plan


def _beads(plan: Plan) -> bool:
    """Whether the deck is the granular one of beads in SI (``granular``); a
    dissipative chain of equal grains is the compact deck in the granular contact."""
    return plan.pair == "granular" and plan.scene.chain is not None


def build(plan: Plan, style: Style = TAILORED, lay: Layout | None = None) -> dict[str, str]:
    """Every file of the deck, by name."""
    lay = layout(plan) if lay is None else lay
    if _beads(plan):
        return granular.build_files(plan, lay)
    files = {INPUT: input_text(plan, lay, style), DATA: data_text(plan, lay)}
    if plan.pair == "table":
        files[TABLE] = table_text(plan, lay, style)
    files.update(schedule_files(plan))
    return files


def prepare(plan: Plan, lay: Layout, style: Style = TAILORED) -> None:
    """The deck's costliest part, its contact table's text, made now and kept
    for the ``build`` that follows (``table.table_text`` keeps a few)."""
    if plan.pair == "table" and not _beads(plan):
        table_text(plan, lay, style)


def script(plan: Plan, folder: Path, style: Style = TAILORED, lay: Layout | None = None) -> str:
    """The deck's input script with every file it names under ``folder``, by
    absolute path: what a session runs (the deck written there is ``build``'s)."""
    lay = layout(plan) if lay is None else lay
    if _beads(plan):
        return granular.input_text(plan, lay, folder)
    return input_text(plan, lay, style, folder)


def write(plan: Plan, folder, style: Style = TAILORED, lay: Layout | None = None) -> dict[str, str]:
    """Write the deck's files into ``folder`` (which exists); the files' text, by name."""
    files = build(plan, style, lay)
    for name, text in files.items():
        (Path(folder) / name).write_text(text)
    return files
