"""LAMMPS input for a scene, as text made by pure functions.

``build(scene)`` returns every file of a standalone deck (input script, data
file, contact table, snapshot schedule) as ``{name: text}``. Nothing here does
I/O or needs LAMMPS; the same text is written beside a run's outputs and fed to
the engine, and runs unchanged with ``lmp -in in.granchain``.

Geometry: the chain lies along z, which is the depth coordinate, so gravity
and the impulse point along +z. Atom ids 1..N are the grains from the top;
atom N + 1 (type 2) is the fixed floor, a grain that never moves. Floats are
written with 17 significant digits, which round-trips every double.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import contact
from .scene import Scene

INPUT = "in.granchain"
DATA = "chain.data"
TABLE = "contact.table"
# the run is cut into segments (scene.segment_ends); segment k writes its own
# dump files, complete (closed by undump) as soon as segment k + 1 starts
SCHEDULE = "snapshots.{k}.steps"
PROBE_DUMP = "probes.{k}.dump"
SNAPSHOT_DUMP = "snapshots.{k}.dump"
LOG = "log.lammps"
TABLE_KEYWORD = "CONTACT"
FULL_DUMP = "chain.dump"


@dataclasses.dataclass(frozen=True)
class Style:
    """How much the deck does beyond what the observables need.

    The default is the tailored deck. The other settings exist to measure what
    each saving is worth (``granchain bench``): ``neighbor_check`` tests every
    step whether the neighbour list must be rebuilt (where no contact can open,
    ``Scene.contacts_stay_closed``, it never must, and the tailored deck builds
    it once per segment); ``thermo_every`` computes
    and prints the energy that often; ``full_dump_every`` dumps every grain,
    all positions and velocities, that often; ``generous_table`` replaces the
    scene's table with one linear table of ``GENEROUS_POINTS`` knots, even in r,
    over every overlap the geometry can hold.
    """

    neighbor_check: bool = False
    thermo_every: int = 0
    full_dump_every: int = 0
    generous_table: bool = False


TAILORED = Style()
GENEROUS_POINTS = 1_000_000
GENEROUS_INNER = 0.1        # generous table: from r = 0.1 D0' to D0'


def fmt(x: float) -> str:
    """A float as text that reads back to the same double."""
    return repr(float(x))


def table_span(scene: Scene, style: Style = TAILORED) -> tuple[float, int, str]:
    """Inner distance, knots and spacing (``RSQ`` or ``R``) of the written table."""
    d0 = scene.deck_diameter
    if style.generous_table:
        return GENEROUS_INNER * d0, GENEROUS_POINTS, "R"
    return d0 - scene.max_overlap, scene.table_length, scene.table_spacing.upper()


def table_rows(scene: Scene, style: Style = TAILORED) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distances, energies and forces of the contact table, evenly spaced in r**2
    (or in r, with ``table_spacing="r"``).

    The table spans ``r`` from ``D0 - max_overlap`` to the cutoff ``D0``: the
    force ``eta (D0 - r)**p`` and energy ``eta (D0 - r)**(p+1) / (p+1)`` vanish
    at the cutoff, and beyond it the pair is not computed at all (no tension).
    Spacing in r**2 lets LAMMPS use the file's values as its own knots.
    """
    d0 = scene.deck_diameter
    rlo, n, spacing = table_span(scene, style)
    if spacing == "RSQ":
        r = np.sqrt(rlo * rlo + (d0 * d0 - rlo * rlo) * np.arange(n) / (n - 1))
    else:
        r = rlo + (d0 - rlo) * np.arange(n) / (n - 1)
    r[-1] = d0
    delta = d0 - r
    return r, contact.energy(delta, scene.eta, scene.p), contact.force(delta, scene.eta, scene.p)


def table_text(scene: Scene, style: Style = TAILORED) -> str:
    r, e, f = table_rows(scene, style)
    d0, p, eta = scene.deck_diameter, scene.p, scene.eta
    rlo, _, spacing = table_span(scene, style)
    fplo = -p * eta * (d0 - rlo) ** (p - 1.0)   # dF/dr at both ends (p >= 1)
    fphi = -eta if p == 1.0 else 0.0
    header = f"N {len(r)} {spacing} {fmt(rlo)} {fmt(d0)} FPRIME {fmt(fplo)} {fmt(fphi)}"
    lines = [
        "# granchain contact table: F = eta*(D0-r)^p, E = eta*(D0-r)^(p+1)/(p+1)",
        f"# eta = {fmt(eta)}, p = {fmt(p)}, D0 = {fmt(d0)}",
        "",
        TABLE_KEYWORD,
        header,
        "",
    ]
    lines += [f"{i + 1} {fmt(ri)} {fmt(ei)} {fmt(fi)}" for i, (ri, ei, fi) in enumerate(zip(r, e, f))]
    return "\n".join(lines) + "\n"


def grain_type(scene: Scene, atom: int) -> int:
    """Atom type of atom id ``atom`` (1-based); the floor is the last type."""
    k = scene.deck_types
    return k + 1 if atom > scene.grains else (atom - 1) % k + 1


def exclusions(scene: Scene) -> list[tuple[int, int]]:
    """Type pairs that never touch: not adjacent in the cycle, and the floor with
    every type but the bottom grain's."""
    k = scene.deck_types
    pairs = []
    if k > 1:
        pairs += [(i, j) for i in range(1, k + 1) for j in range(i + 1, k + 1)
                  if min(j - i, k - (j - i)) >= 2]
        bottom = grain_type(scene, scene.grains)
        pairs += [(t, k + 1) for t in range(1, k + 1) if t != bottom]
    return pairs


def data_text(scene: Scene) -> str:
    z = scene.static_positions
    d0 = scene.deck_diameter
    k = scene.deck_types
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
        *[f"{t} {fmt(scene.mass)}" for t in range(1, k + 2)],
        "",
        "Atoms # atomic",
        "",
    ]
    lines += [f"{i + 1} {grain_type(scene, i + 1)} 0 0 {fmt(zi)}" for i, zi in enumerate(z)]
    return "\n".join(lines) + "\n"


def segment_snapshots(scene: Scene) -> list[list[int]]:
    """Snapshot steps falling in each segment (a step on a boundary belongs to
    the segment it ends)."""
    out, start = [], 0
    for end in scene.segment_ends:
        out.append([int(x) for x in scene.snapshot_steps if start < x <= end])
        start = end
    return out


def schedule_text(steps: list[int], end: int) -> str:
    """A segment's snapshot steps, one per line, read by a file-style variable,
    and a sentinel past the segment's end."""
    return "\n".join(str(int(x)) for x in [*steps, end + 1]) + "\n"


def _segment_lines(scene: Scene, k: int, start: int, end: int, snaps: list[int]) -> list[str]:
    lines = [
        f"# segment {k}: steps {start} to {end}",
        f"dump            probes probes custom {scene.sample_every} {PROBE_DUMP.format(k=k)} "
        "id x y z vz c_disp[3]",
        "dump_modify     probes sort id format float %.17g"
        + (f" delay {start + 1}" if start else ""),   # step `start` closed the last segment
    ]
    if snaps:
        lines += [
            f"variable        snapfile file {SCHEDULE.format(k=k)}",
            "variable        snapstep equal next(snapfile)",
            f"dump            snapshots chain custom 1 {SNAPSHOT_DUMP.format(k=k)} id x y z vz",
            "dump_modify     snapshots sort id format float %.17g every v_snapstep first no",
        ]
    lines.append(f"run             {end - start}")
    lines.append("undump          probes")
    if snaps:
        lines += ["undump          snapshots", "variable        snapfile delete"]
    return lines + [""]


def _pair_lines(scene: Scene, style: Style) -> list[str]:
    d0 = scene.deck_diameter
    if scene.pair == "lepton":   # lepton takes the energy; the force is its derivative
        law = f"{fmt(scene.eta / (scene.p + 1.0))}*({fmt(d0)}-r)^{fmt(scene.p + 1.0)}"
        return [f"pair_style      lepton {fmt(d0)}",
                f'pair_coeff      * * "{law}"']
    _, n, _ = table_span(scene, style)
    table_style = "linear" if style.generous_table else scene.table_style
    return [f"pair_style      table {table_style} {n}",
            f"pair_coeff      * * {TABLE} {TABLE_KEYWORD} {fmt(d0)}"]


ENERGY_COLUMNS = ("Step", "c_ke", "c_pe", "f_gravity")   # thermo columns, as LAMMPS heads them


def _extra_output(scene: Scene, style: Style) -> list[str]:
    lines = [
        "compute         ke all ke",
        "compute         pe all pe pair",
        "thermo_style    custom step c_ke c_pe f_gravity",
        "thermo_modify   norm no format float %.17g",
        f"thermo          {style.thermo_every}",
    ]
    if style.full_dump_every:
        lines += [f"dump            everything all custom {style.full_dump_every} {FULL_DUMP} "
                  "id type x y z vx vy vz",
                  "dump_modify     everything sort id format float %.17g"]
    return lines


def setup_text(scene: Scene, style: Style = TAILORED) -> str:
    """The deck up to its first run: atoms, contact, neighbours, fixes, step,
    output. Every ``run`` prints the total energy (kinetic, pair, gravity's
    field) at its first and last step, to 17 digits (see ``energy``)."""
    n = scene.grains
    probes = " ".join(str(int(g)) for g in scene.probe_grains)
    d0 = scene.deck_diameter
    weight = scene.mass * scene.gravity
    lines = [
        "# granchain: vertical granular chain under gravity, impulse on the top grain",
        f"# p = {fmt(scene.p)}, eta = {fmt(scene.eta)}, m = {fmt(scene.mass)}, "
        f"D0 = {fmt(scene.diameter)}, g = {fmt(scene.gravity)}, N = {n}, v_i = {fmt(scene.v_impulse)}",
        "# z is depth: gravity and the impulse point along +z",
        f"# contact distance {fmt(d0)}: grain n is shifted by (n-1)*(D0 - {fmt(d0)}), which",
        "# leaves every overlap, force and velocity as they are and keeps coordinates small",
        "units           lj",
        "atom_style      atomic",
        "atom_modify     map array",
        "boundary        f f m",   # z shrink-wraps: a grain thrown upward is never lost
        "processors      1 1 *",
        f"read_data       {DATA}",
        "",
        *_pair_lines(scene, style),
        # Neighbours never change: grains that are not neighbours stay beyond
        # cutoff + skin or are excluded by type. When no contact can open, the
        # list built as each segment starts holds every pair that can touch;
        # otherwise a gap wider than skin/2 rebuilds it.
        f"neighbor        {fmt(scene.deck_skin)} bin",
        "neigh_modify    once yes" if scene.contacts_stay_closed and not style.neighbor_check
        else "neigh_modify    every 1 delay 0 check yes",
        *([f"# types cycle 1..{scene.deck_types} down the chain and {scene.deck_types + 1} is the floor;",
           "# only grains next to each other in the chain may touch"]
          if exclusions(scene) else []),
        *[f"neigh_modify    exclude type {i} {j}" for i, j in exclusions(scene)],
        "",
        f"group           chain id 1:{n}",   # atom {n + 1}, the floor, is never integrated
        "group           top id 1",
        f"group           probes id {probes}",
        "fix             move chain nve",
        f"fix             gravity chain addforce 0.0 0.0 {fmt(weight)}",
        "compute         disp probes displace/atom",
        f"velocity        top set 0.0 0.0 {fmt(scene.v_impulse)} units box",
        "",
        f"timestep        {fmt(scene.dt)}",
        *_extra_output(scene, style),
        "",
    ]
    return "\n".join(lines)


def input_text(scene: Scene, style: Style = TAILORED) -> str:
    lines = [setup_text(scene, style)]
    start = 0
    for k, (end, snaps) in enumerate(zip(scene.segment_ends, segment_snapshots(scene))):
        lines += _segment_lines(scene, k, start, end, snaps)
        start = end
    return "\n".join(lines)


def build(scene: Scene, style: Style = TAILORED) -> dict[str, str]:
    """Every file of the deck, by name."""
    files = {INPUT: input_text(scene, style), DATA: data_text(scene)}
    if scene.pair == "table":
        files[TABLE] = table_text(scene, style)
    for k, (end, snaps) in enumerate(zip(scene.segment_ends, segment_snapshots(scene))):
        if snaps:
            files[SCHEDULE.format(k=k)] = schedule_text(snaps, end)
    return files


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
    ``sample_every`` (the probe dump's interval), ``static_overlaps`` (contacts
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
    (dump,) = {tuple(w[:5]) for w in find("dump", "probes", "probes", "custom")}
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
