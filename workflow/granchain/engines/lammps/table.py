"""The contact table of a deck: ``F = eta (D0' - r)**p`` and its energy at the
layout's knots, one section per contact class (``pair_style table``)."""

from __future__ import annotations

import functools

import numpy as np

from .names import TABLE_KEYWORD
from .style import GENEROUS_INNER, TAILORED, Style
from .text import fmt
from ...model import contact
from ...model.layout import Layout
from ...model.plan import Plan


def table_span(plan: Plan, lay: Layout, style: Style = TAILORED) -> tuple[float, int, str]:
    """Inner distance, knots and spacing (``RSQ`` or ``R``) of the written table."""
    d0 = lay.diameter
    if style.generous_table:     # wider than the tailored table, on a compact deck too
        inner = min(GENEROUS_INNER * d0, 0.5 * (d0 - plan.bounds.max_overlap))
        return inner, style.generous_points, "R"
    return d0 - plan.bounds.max_overlap, lay.table_length, plan.scene.table_spacing.upper()


def table_rows(plan: Plan, lay: Layout, style: Style = TAILORED,
               eta: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances, energies and forces of the contact table, evenly spaced in r**2
    (or in r, with ``table_spacing="r"``).

    The table spans ``r`` from ``D0 - max_overlap`` to the cutoff ``D0``: the
    force ``eta (D0 - r)**p`` and energy ``eta (D0 - r)**(p+1) / (p+1)`` vanish
    at the cutoff, and beyond it the pair is not computed at all (no tension).
    Spacing in r**2 lets LAMMPS use the file's values as its own knots.
    """
    rlo, n, spacing = table_span(plan, lay, style)
    return _rows(rlo, lay.diameter, n, spacing, lay.classes[0] if eta is None else eta,
                 plan.scene.p)


def _rows(rlo: float, d0: float, n: int, spacing: str, eta: float, p: float):
    if spacing == "RSQ":
        r = np.sqrt(rlo * rlo + (d0 * d0 - rlo * rlo) * np.arange(n) / (n - 1))
    else:
        r = rlo + (d0 - rlo) * np.arange(n) / (n - 1)
    r[-1] = d0
    delta = d0 - r
    return r, contact.energy(delta, eta, p), contact.force(delta, eta, p)


def table_keyword(k: int) -> str:
    """The table section of contact class k (equal grains have only CONTACT)."""
    return TABLE_KEYWORD if k == 0 else f"{TABLE_KEYWORD}_{k}"


def table_text(plan: Plan, lay: Layout, style: Style = TAILORED) -> str:
    """Every contact class's table, one section each (``table_keyword``). The
    text is kept for the scenes that follow in the process (a few): scenes of
    one contact law over one span share it, and formatting its tens of
    thousands of knots is most of what a small scene's deck costs."""
    rlo, n, spacing = table_span(plan, lay, style)
    return _text(float(plan.scene.p), tuple(float(e) for e in lay.classes), float(lay.diameter),
                 float(rlo), int(n), spacing)


@functools.lru_cache(maxsize=4)
def _text(p: float, classes: tuple, d0: float, rlo: float, n: int, spacing: str) -> str:
    lines = []
    for k, eta in enumerate(classes):
        r, e, f = _rows(rlo, d0, n, spacing, eta, p)
        fplo = -p * eta * (d0 - rlo) ** (p - 1.0)   # dF/dr at both ends (p >= 1)
        fphi = -eta if p == 1.0 else 0.0
        header = f"N {len(r)} {spacing} {fmt(rlo)} {fmt(d0)} FPRIME {fmt(fplo)} {fmt(fphi)}"
        if k == 0:
            lines += ["# granchain contact table: F = eta*(D0-r)^p, E = eta*(D0-r)^(p+1)/(p+1)",
                      f"# eta = {fmt(eta)}, p = {fmt(p)}, D0 = {fmt(d0)}"]
        else:
            lines += ["", f"# eta = {fmt(eta)}"]
        lines += ["", table_keyword(k), header, ""]
        # Python floats' repr is fmt's text, without a call per number
        lines += [f"{i} {ri!r} {ei!r} {fi!r}"
                  for i, (ri, ei, fi) in enumerate(zip(r.tolist(), e.tolist(), f.tolist()), 1)]
    return "\n".join(lines) + "\n"
