"""The deck's data file: grains 1..N at the layout's equilibrium, atom N + 1 the floor."""

from __future__ import annotations

import math

from .damping import FLOOR_MASS_FACTOR
from .text import fmt
from ...model.layout import Layout
from ...model.plan import Plan


def data_text(plan: Plan, lay: Layout) -> str:
    """The data file LAMMPS reads: box, masses by type, and every atom's type and z."""
    z = lay.positions
    d0 = lay.diameter
    k = lay.grain_types
    lines = [
        "granchain: grains 1..N at equilibrium (Eq. 4), atom N+1 is the floor",
        "",
        f"{len(z)} atoms",
        f"{k + 1} atom types",
        "",
        f"{fmt(-d0)} {fmt(d0)} xlo xhi",
        f"{fmt(-d0)} {fmt(d0)} ylo yhi",
        f"{fmt(z[0] - d0)} {fmt(z[-1] + d0)} zlo zhi",
        "",
        "Masses",
        "",
        *[f"{t} {fmt(m)}" for t, m in enumerate(lay.type_masses, start=1)],
        "",
        "Atoms # atomic",
        "",
    ]
    if plan.damping is not None:       # spheres of the contact distance, each of its type's mass
        return sphere_data_text(plan, lay, lines[:lines.index("Masses")])
    lines += [f"{i + 1} {t} 0 0 {fmt(zi)}" for i, (t, zi) in enumerate(zip(lay.atom_types, z))]
    return "\n".join(lines) + "\n"


def sphere_data_text(plan: Plan, lay: Layout, head: list[str]) -> str:
    """The damped deck's atoms (``atom_style sphere``): diameter the layout's
    contact distance, density its type's mass over that sphere (the floor's a
    ``FLOOR_MASS_FACTOR`` heavier: a contact with it has the grain's mass as m_eff)."""
    d0 = lay.diameter
    volume = math.pi * d0 ** 3 / 6.0
    masses = list(lay.type_masses[:-1]) + [FLOOR_MASS_FACTOR * max(lay.type_masses[:-1])]
    xs = [0.0] * len(lay.positions)
    if lay.wound:
        head = _wound_box(lay, head)
        xs = [float(k) * lay.lane_width for k in lay.lanes]
    lines = head + ["Atoms # sphere", ""]
    lines += [f"{i + 1} {t} {fmt(d0)} {fmt(masses[t - 1] / volume)} {fmt(x)} 0 {fmt(zi)}"
              for i, (t, x, zi) in enumerate(zip(lay.atom_types, xs, lay.positions))]
    return "\n".join(lines) + "\n"


def _wound_box(lay: Layout, head: list[str]) -> list[str]:
    """The header's box for a wound deck (``model.layout``): lanes x = 0, w,
    ..., (M - 1) w, z periodic over a lane's length L, the third edge (-w, 0,
    L); x spans one lane more than the lanes, so that a lane's last grains
    (sheared by -w over L) are still inside."""
    w, period, lanes = lay.lane_width, lay.period, int(lay.lanes[-1]) + 1
    box = {"xlo xhi": f"{fmt(-0.5 * w)} {fmt((lanes + 0.5) * w)} xlo xhi",
           "zlo zhi": f"{fmt(-0.5 * period)} {fmt(0.5 * period)} zlo zhi\n"
                      f"0.0 {fmt(-w)} 0.0 xy xz yz"}
    return [next((box[k] for k in box if line.endswith(k)), line) for line in head]
