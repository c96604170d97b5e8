"""A deck read back: what its commands and files tell LAMMPS (``read_back``),
for the tests that hold a deck to its scene."""

from __future__ import annotations

import numpy as np

from .names import DATA, INPUT


def read_back(files: dict[str, str]) -> dict:
    """What a deck (``build``'s files, by name) tells LAMMPS, parsed back.

    Every value is read from a command or from data LAMMPS itself reads, never
    from the descriptive comments, with one exception: ``diameter``, the grains'
    real diameter D0. A compact deck never uses it (its commands and coordinates
    hold the contact distance ``deck_diameter``), so it is read from the input's
    header comment (``# p = ..., D0 = ...``), the only place the deck states it.

    Keys: ``grains`` (``group chain id 1:N``), ``atoms`` (the data file's count,
    grains and floor), ``deck_types`` (atom types but the floor's), ``mass``
    (``Masses``, the same for every type), ``gravity`` (``fix addforce``'s force
    over the mass), ``v_impulse`` (the ``velocity`` command on group ``top``,
    ``top_grains`` its atom ids), ``timestep``, ``deck_diameter`` (the pair's
    cutoff), ``skin`` (``neighbor``), ``pair`` (``table`` or ``lepton``), ``p``
    and ``eta`` (for a table, fitted to two knots as ``F = eta (D0' - r)**p``:
    the first knot and the last with a force, the widest ratio of overlaps the
    table holds; for lepton, from the energy expression ``A (D0' - r)**q``:
    ``p = q - 1``, ``eta = A q``), ``table_style`` and ``table_length`` (``pair_style
    table``'s style and N), ``table_knots`` and ``table_spacing`` (the table's own
    header: N and ``rsq`` or ``r``), ``probe_grains`` (``group probes``),
    ``sample_every`` (the probe dump's interval, over the probes and their neighbours), ``static_overlaps`` (contacts
    1..N, the floor's last: ``deck_diameter`` minus the differences of the data
    file's coordinates, which is what LAMMPS computes), ``steps`` (the sum of the
    ``run`` commands), ``diameter`` (see above). Table and lepton entries are
    ``None`` for the other pair style.
    """
    commands = []
    header = None
    for line in files[INPUT].splitlines():
        if header is None and line.startswith("# p = "):
            header = line
        words = line.split("#", 1)[0].split()   # no value the deck writes holds a '#'
        if words:
            commands.append(words)

    def find(*head):
        found = [w for w in commands if tuple(w[:len(head)]) == head]
        if not found:
            raise ValueError(f"the deck has no command {' '.join(head)}")
        return found

    if header is None:
        raise ValueError("the deck has no header comment '# p = ..., D0 = ...'")
    out = {}
    described = dict(part.strip().split(" = ", 1) for part in header.lstrip("# ").split(","))
    out["diameter"] = float(described["D0"])

    # data file: counts, masses and the coordinates along z, in atom id order
    data = files[DATA].splitlines()
    atoms = next(int(line.split()[0]) for line in data if line.strip().endswith(" atoms"))
    types = next(int(line.split()[0]) for line in data if line.strip().endswith(" atom types"))

    def section(name, rows):
        start = next(i for i, line in enumerate(data) if line.split("#", 1)[0].strip() == name)
        return [line.split() for line in data[start + 2:start + 2 + rows]]

    masses = {int(t): float(m) for t, m in section("Masses", types)}
    if len(set(masses.values())) != 1:
        raise ValueError(f"the grains' masses differ: {masses}")
    rows = sorted((int(r[0]), float(r[4])) for r in section("Atoms", atoms))
    if [i for i, _ in rows] != list(range(1, atoms + 1)):
        raise ValueError("the data file's atom ids are not 1..N+1")
    z = np.array([zi for _, zi in rows])
    out.update(atoms=atoms, deck_types=types - 1, mass=masses[1])

    (chain,) = find("group", "chain", "id")
    first, last = (int(x) for x in chain[3].split(":"))
    if first != 1:
        raise ValueError(f"the integrated chain starts at atom {first}, not 1")
    out["grains"] = last
    (force,) = [w for w in find("fix") if w[3] == "addforce"]
    out["gravity"] = float(force[6]) / out["mass"]
    (top,) = find("group", "top", "id")
    (velocity,) = find("velocity", "top", "set")
    out.update(top_grains=[int(x) for x in top[3:]], v_impulse=float(velocity[5]))
    (timestep,) = find("timestep")
    out["timestep"] = float(timestep[1])
    (neighbor,) = find("neighbor")
    out["skin"] = float(neighbor[1])
    (probes,) = find("group", "probes", "id")
    out["probe_grains"] = np.array([int(x) for x in probes[3:]])
    (dump,) = {tuple(w[:5]) for w in find("dump", "probes", "sensors", "custom")}
    out["sample_every"] = int(dump[4])
    out["steps"] = sum(int(w[1]) for w in find("run"))

    (style,) = find("pair_style")
    (coeff,) = find("pair_coeff")
    out["pair"] = style[1]
    out.update(table_style=None, table_length=None, table_knots=None, table_spacing=None)
    if style[1] == "lepton":
        d0 = float(style[2])
        law = coeff[3].strip('"')                 # A*(D0'-r)^q, the pair energy
        a, rest = law.split("*(", 1)
        d_law, q = rest.split("-r)^", 1)
        if float(d_law) != d0:
            raise ValueError(f"the lepton law's contact distance {d_law} is not the cutoff {d0!r}")
        q = float(q)
        out.update(p=q - 1.0, eta=float(a) * q)
    elif style[1] == "table":
        d0 = float(coeff[5])
        table = files[coeff[3]].splitlines()
        start = table.index(coeff[4])
        knots_header = table[start + 1].split()
        knots = int(knots_header[1])
        values = np.array(" ".join(table[start + 3:start + 3 + knots]).split(), dtype=float)
        r, f = values.reshape(knots, 4)[:, 1], values.reshape(knots, 4)[:, 3]
        loaded = np.flatnonzero(f > 0)
        i, j = loaded[0], loaded[-1]
        d1, d2 = d0 - r[i], d0 - r[j]
        p = float(np.log(f[i] / f[j]) / np.log(d1 / d2))
        out.update(p=p, eta=float(f[i] / d1 ** p), table_style=style[2],
                   table_length=int(style[3]), table_knots=knots,
                   table_spacing=knots_header[2].lower())
    else:
        raise ValueError(f"pair style {style[1]} is not one a granchain deck writes")
    out["deck_diameter"] = d0
    out["static_overlaps"] = d0 - np.diff(z)
    return out
