"""LAMMPS input for a plan, as text made by pure functions.

``build(plan)`` returns every file of a standalone deck (input script, data
file, contact table, snapshot schedule) as ``{name: text}``; ``write(plan,
folder)`` is the one place a deck is written to disk. Nothing else here does
I/O or needs LAMMPS; the same text is written beside a run's outputs and fed to
the engine, and runs unchanged with ``lmp -in in.granchain``.

Geometry: the chain lies along z, which is the depth coordinate, so gravity
and the impulse point along +z. Atom ids 1..N are the grains from the top;
atom N + 1 (the last type) is the fixed floor, a grain that never moves. Floats
are written with 17 significant digits, which round-trips every double. The
deck's own geometry (a contact distance shorter than the diameter, atom types
cycled down the chain) and its table's knots are chosen by ``layout``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..model import budget, contact, window
from ..model.plan import TABLE_MARGIN, Plan, refusing_extremes

INPUT = "in.granchain"
DATA = "chain.data"
TABLE = "contact.table"
# the run is cut into segments (plan.schedule.segment_ends); segment k writes its
# own dump files, complete (closed by undump) as soon as segment k + 1 starts; a
# segment is one ``run``, or several where the window grows (``runs``)
SCHEDULE = "snapshots.{k}.{j}.steps"    # run j of segment k
PROBE_DUMP = "probes.{k}.dump"
SNAPSHOT_DUMP = "snapshots.{k}.dump"
LOG = "log.lammps"
TABLE_KEYWORD = "CONTACT"
FULL_DUMP = "chain.dump"
# compact deck: contact distance / max_overlap. LAMMPS's rounding noise goes as
# the coordinates' rms ulp, which goes as the chain's extent, sum(D0' - delta_n):
# on the default scene 1.5 left LAMMPS 1.65e-9 (median over probes) from the
# reference, 1.2 1.17e-9, 1.1 0.99e-9, 1.05 0.82e-9; the largest overlap the
# table covers then sits at r = 0.05 max_overlap, still clear of r = 0
COMPACT_DIAMETER = 1.05
COMPACT_SKIN = 1.0           # compact deck: neighbour skin / max_overlap
# the fewest atom types that keep every pair but neighbours apart: grains K - 1
# apart are at least (K - 1)(D0' - max_overlap) apart, beyond D0' + skin
COMPACT_TYPES = math.floor((COMPACT_DIAMETER + COMPACT_SKIN) / (COMPACT_DIAMETER - 1.0)
                           + 1e-9) + 2
# LAMMPS splines F(r)/r against r**2 at run time; where r is small (a compact
# deck) that function is steep, so its knots must be close relative to r**2 at
# the smallest r the run can reach (the rigorous overlap bound, without the
# table's margin).
RSQ_RELATIVE_SPACING = 1.0 / 400.0
MAX_TABLE_POINTS = 2_000_000
# a striker starts at zero overlap, r = D0' to the last bit, where LAMMPS's table
# lookup may round past its last knot ("Pair distance > table outer cutoff"); a
# chain of beads cuts its pairs off this fraction short of D0' (the force there
# is eta (1e-9 D0')**1.5, nothing)
CUTOFF_SHORTFALL = 1e-9


@dataclasses.dataclass(frozen=True, eq=False)
class Layout:
    """The deck's geometry and table.

    diameter: the contact distance written into the deck. The diameter enters
    Eq. 1 only through the overlap ``D0 - (z_{n+1} - z_n)``: shifting grain n
    by ``(n - 1)(D0 - D0')`` maps a chain of diameter D0 onto one of diameter
    D0' with the same overlaps, forces and motion, exactly. LAMMPS stores
    absolute coordinates and rounds every position update to an ulp of them, a
    noise that grows with the chain's extent (a 3000-grain chain of D0 = 100
    spans 3e5). A compact deck uses ``D0' = COMPACT_DIAMETER * max_overlap``;
    grains then sit closer than a contact distance to their second neighbours,
    which ``types`` keeps apart.

    types: atom types cycled down the chain, grain n of type ``(n - 1) % K + 1``.
    Only types adjacent in the cycle interact (the deck excludes every other
    pair from the neighbour list), so the nearest same-class pair beyond a
    contact is K - 1 grains apart: at least ``(K - 1)(D0' - max_overlap)``,
    beyond the cutoff plus skin. skin: the neighbour skin; any gap wider than
    skin/2 triggers a (cheap) rebuild. positions: the equilibrium depth
    coordinate of grains 1..N and the floor (N + 1 values), centred on zero
    (rounding of a coordinate is half an ulp of its magnitude, so centring
    halves the largest one; on the default scene an origin at the top doubled
    LAMMPS's largest difference from the reference, one at three quarters of
    the chain raised it by half). table_length: knots of the contact table.
    """

    diameter: float
    types: int
    skin: float
    positions: np.ndarray
    table_length: int
    atom_types: tuple = ()         # type of atoms 1..N+1 (the floor's last)
    type_masses: tuple = ()        # mass of types 1..T+1 (the floor's last)
    classes: tuple = ()            # eta of each contact table (one table for equal grains)
    pair_classes: tuple = ()       # ((type a, type b, class), ...) for every pair that touches

    @property
    def grain_types(self) -> int:
        """Atom types of grains (the floor's type is one more)."""
        return len(self.type_masses) - 1

    @property
    def start_overlaps(self) -> np.ndarray:
        """The overlaps at t = 0 as LAMMPS computes them from the data file."""
        return self.diameter - np.diff(self.positions)

    @property
    def largest_coordinate(self) -> float:
        return float(np.max(np.abs(self.positions)))


def layout(plan: Plan) -> Layout:
    """The deck's geometry and table for ``plan`` (see Layout)."""
    s, bounds, st = plan.scene, plan.bounds, plan.statics
    with refusing_extremes(s):
        diameter = float(np.min(st.diameters))
        d0 = min(diameter, COMPACT_DIAMETER * bounds.max_overlap) if s.compact_deck else diameter
        cycle = COMPACT_TYPES if d0 < diameter else 1
        skin = COMPACT_SKIN * bounds.max_overlap if cycle > 1 else 0.25 * d0
        gaps = d0 - st.start
        z = np.concatenate([[0.0], np.cumsum(gaps)])
        z = z - np.round(0.5 * z[-1])
        z.flags.writeable = False
        if s.chain is None:
            # equal grains: types cycle 1..K down the chain, K + 1 is the floor; one table
            types = [i % cycle + 1 for i in range(plan.grains)]
            masses = [st.masses[0]] * (cycle + 1)
            classes, floor_type = [float(st.etas[0])], cycle + 1
        else:
            # a grain's type: its species and its place in the cycle
            kinds = s.chain.species()[0]
            keys = list(dict.fromkeys((int(k), i % cycle) for i, k in enumerate(kinds)))
            types = [keys.index((int(k), i % cycle)) + 1 for i, k in enumerate(kinds)]
            masses = [0.0] * len(keys)
            for i, t in enumerate(types):
                masses[t - 1] = float(st.masses[i])
            masses.append(float(st.masses[-1]))      # the floor never moves; any mass will do
            classes = list(dict.fromkeys(float(e) for e in st.etas))
            floor_type = len(keys) + 1
        atoms = types + [floor_type]
        pairs = {}
        for i in range(len(types)):
            a, b = sorted((atoms[i], atoms[i + 1]))
            pairs[(a, b)] = classes.index(float(st.etas[i]))
        return Layout(diameter=d0, types=floor_type - 1, skin=skin,
                      positions=z, table_length=_table_length(plan, d0),
                      atom_types=tuple(atoms), type_masses=tuple(float(m) for m in masses),
                      classes=tuple(classes),
                      pair_classes=tuple((a, b, c) for (a, b), c in pairs.items()))


def _table_length(plan: Plan, d0: float) -> int:
    """Knots, evenly spaced in r**2 from ``(D0' - max_overlap)**2`` to ``D0'**2``.

    An r**2 step dg is dr = dg / 2r in r: coarsest at the deepest overlap,
    finest at contact. The step meets the budget's ``table_spacing`` where it
    matters (at the deepest overlap for the static chain, measured to leave
    LAMMPS at its rounding floor; at contact where contacts open), and
    ``RSQ_RELATIVE_SPACING`` relative to the smallest r**2 the run can reach.
    """
    s = plan.scene
    if s.table_points is not None:
        return int(s.table_points)
    r_lo = d0 - plan.bounds.max_overlap
    r_reach = d0 - plan.bounds.max_overlap / TABLE_MARGIN
    where = d0 if plan.bounds.strongly_nonlinear else r_reach
    dg = min(r_reach * r_reach * RSQ_RELATIVE_SPACING * budget.table_factor(s.tolerance),
             2.0 * where * plan.budget.table_spacing)
    n = math.ceil((d0 * d0 - r_lo * r_lo) / dg) + 1
    return int(min(max(n, 1000), MAX_TABLE_POINTS))


def record(plan: Plan, lay: Layout) -> dict:
    """What a run records of the deck's choices."""
    d0 = lay.diameter
    return {"table_length": lay.table_length,
            "table_spacing_rsq": (d0 ** 2 - (d0 - plan.bounds.max_overlap) ** 2)
                                 / (lay.table_length - 1),
            "deck_diameter": d0, "deck_types": lay.types, "deck_skin": lay.skin}


@dataclasses.dataclass(frozen=True)
class Style:
    """How much the deck does beyond what the observables need.

    The default is the tailored deck. The other settings exist to measure what
    each saving is worth (``granchain bench``): ``neighbor_check`` tests every
    step whether the neighbour list must be rebuilt (where no contact can open,
    ``plan.bounds.contacts_stay_closed``, it never must, and the tailored deck builds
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
GENEROUS_INNER = 0.1        # generous table: from r = 0.1 D0' (or half the tailored inner r) to D0'


def fmt(x: float) -> str:
    """A float as text that reads back to the same double."""
    return repr(float(x))


def table_span(plan: Plan, lay: Layout, style: Style = TAILORED) -> tuple[float, int, str]:
    """Inner distance, knots and spacing (``RSQ`` or ``R``) of the written table."""
    d0 = lay.diameter
    if style.generous_table:     # wider than the tailored table, on a compact deck too
        inner = min(GENEROUS_INNER * d0, 0.5 * (d0 - plan.bounds.max_overlap))
        return inner, GENEROUS_POINTS, "R"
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
    d0 = lay.diameter
    rlo, n, spacing = table_span(plan, lay, style)
    if spacing == "RSQ":
        r = np.sqrt(rlo * rlo + (d0 * d0 - rlo * rlo) * np.arange(n) / (n - 1))
    else:
        r = rlo + (d0 - rlo) * np.arange(n) / (n - 1)
    r[-1] = d0
    delta = d0 - r
    eta = lay.classes[0] if eta is None else eta
    p = plan.scene.p
    return r, contact.energy(delta, eta, p), contact.force(delta, eta, p)


def table_keyword(k: int) -> str:
    """The table section of contact class k (equal grains have only CONTACT)."""
    return TABLE_KEYWORD if k == 0 else f"{TABLE_KEYWORD}_{k}"


def table_text(plan: Plan, lay: Layout, style: Style = TAILORED) -> str:
    """Every contact class's table, one section each (``table_keyword``)."""
    d0, p = lay.diameter, plan.scene.p
    rlo, _, spacing = table_span(plan, lay, style)
    lines = []
    for k, eta in enumerate(lay.classes):
        r, e, f = table_rows(plan, lay, style, eta)
        fplo = -p * eta * (d0 - rlo) ** (p - 1.0)   # dF/dr at both ends (p >= 1)
        fphi = -eta if p == 1.0 else 0.0
        header = f"N {len(r)} {spacing} {fmt(rlo)} {fmt(d0)} FPRIME {fmt(fplo)} {fmt(fphi)}"
        if k == 0:
            lines += ["# granchain contact table: F = eta*(D0-r)^p, E = eta*(D0-r)^(p+1)/(p+1)",
                      f"# eta = {fmt(eta)}, p = {fmt(p)}, D0 = {fmt(d0)}"]
        else:
            lines += ["", f"# eta = {fmt(eta)}"]
        lines += ["", table_keyword(k), header, ""]
        lines += [f"{i + 1} {fmt(ri)} {fmt(ei)} {fmt(fi)}"
                  for i, (ri, ei, fi) in enumerate(zip(r, e, f))]
    return "\n".join(lines) + "\n"


def grain_type(plan: Plan, lay: Layout, atom: int) -> int:
    """Atom type of atom id ``atom`` (1-based); the floor is the last type."""
    return lay.atom_types[atom - 1]


def exclusions(plan: Plan, lay: Layout) -> list[tuple[int, int]]:
    """Type pairs that never touch: for equal grains the types not adjacent in
    the cycle, for other chains every pair of grain types that are never
    neighbours; then the floor with every type but the bottom grain's."""
    k = lay.grain_types
    if k <= 1:
        return []
    floor = k + 1
    if plan.scene.chain is None:
        pairs = [(i, j) for i in range(1, k + 1) for j in range(i + 1, k + 1)
                 if min(j - i, k - (j - i)) >= 2]
    else:
        touching = {(a, b) for a, b, _ in lay.pair_classes}
        pairs = [(i, j) for i in range(1, k + 1) for j in range(i + 1, k + 1)
                 if (i, j) not in touching]
    bottom = lay.atom_types[-2]
    pairs += [(t, floor) for t in range(1, k + 1) if t != bottom]
    return pairs


def data_text(plan: Plan, lay: Layout) -> str:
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
    lines += [f"{i + 1} {t} 0 0 {fmt(zi)}" for i, (t, zi) in enumerate(zip(lay.atom_types, z))]
    return "\n".join(lines) + "\n"


def segment_snapshots(plan: Plan) -> list[list[int]]:
    """Snapshot steps falling in each segment (a step on a boundary belongs to
    the segment it ends)."""
    out, start = [], 0
    for end in plan.schedule.segment_ends:
        out.append([int(x) for x in plan.schedule.snapshot_steps if start < x <= end])
        start = end
    return out


def schedule_text(steps: list[int], end: int) -> str:
    """A segment's snapshot steps, one per line, read by a file-style variable,
    and a sentinel past the segment's end."""
    return "\n".join(str(int(x)) for x in [*steps, end + 1]) + "\n"


def sensor_atoms(plan: Plan) -> np.ndarray:
    """Atom ids in the probe dump: every probe grain and, where the scene records
    the forces the probes read (``Scene.forces``), its neighbours (those forces
    need their displacements)."""
    ids = plan.statics.index(plan.schedule.probe_grains) + 1
    if not plan.scene.forces:
        return np.unique(ids)
    around = np.concatenate([ids - 1, ids, ids + 1])
    return np.unique(around[(around >= 1) & (around <= plan.grains)])


def window_lines(n: int, first: bool = False) -> list[str]:
    """Grains 1..n move from here on (``model.window``); the rest, the floor
    among them, stay at their equilibrium, out of the pair list."""
    return [f"group           moving id 1:{n}",
            *([] if first else ["group           resting clear"]),
            "group           resting subtract all moving"]


def window_setup(blocks: list[tuple[int, int]] | None) -> list[str]:
    """The integrator's fix: on the window's grains (``deck_blocks``), or the chain."""
    if not blocks:
        return ["fix             move chain nve"]
    return ["# a window: each run integrates grains 1..n, those the signal can have",
            "# reached; pairs of two resting grains are left out of the pair list",
            *window_lines(blocks[0][1], first=True),
            "neigh_modify    exclude group resting resting",
            "fix             move moving nve"]


@dataclasses.dataclass(frozen=True)
class Run:
    """One ``run`` command of the deck: run ``j`` of segment ``k``, steps
    ``start`` to ``end``, on grains ``1..grains`` (None: the chain; ``grown``:
    the window grows as it starts), with the snapshot steps it takes."""
    k: int
    j: int
    start: int
    end: int
    grains: int | None
    grown: bool
    snaps: tuple[int, ...]

    @property
    def schedule(self) -> str:
        return SCHEDULE.format(k=self.k, j=self.j)


def runs(plan: Plan) -> list[list[Run]]:
    """The deck's runs, segment by segment: one per window block in a segment
    (``deck_blocks``), one per segment without a window. Snapshot steps go to
    the run that ends on or after them (each run has its own schedule: LAMMPS
    reads a dump's step variable afresh as every run starts)."""
    blocks = deck_blocks(plan) or []
    out, start = [], 0
    for k, (end, snaps) in enumerate(zip(plan.schedule.segment_ends, segment_snapshots(plan))):
        mine = [(i, e, n) for i, (e, n) in enumerate(blocks) if start < e <= end]
        if not mine:
            mine = [(None, end, None)]
        seg, at = [], start
        for j, (i, e, n) in enumerate(mine):
            grown = i is not None and i > 0 and blocks[i - 1][1] != n
            seg.append(Run(k, j, at, e, n, grown, tuple(x for x in snaps if at < x <= e)))
            at = e
        out.append(seg)
        start = end
    return out


def schedule_files(plan: Plan) -> dict[str, str]:
    """The snapshot schedule of every run that takes snapshots, by file name."""
    return {r.schedule: schedule_text(list(r.snaps), r.end)
            for seg in runs(plan) for r in seg if r.snaps}


def segment_lines(plan: Plan, segment: list[Run]) -> list[str]:
    """A segment of the run: its probe dump, and each of its runs with the
    window it integrates and the snapshots it takes (appended to the
    segment's one snapshot file)."""
    first = segment[0]
    k, start, end = first.k, first.start, segment[-1].end
    lines = [
        f"# segment {k}: steps {start} to {end}",
        f"dump            probes sensors custom {plan.budget.sample_every} {PROBE_DUMP.format(k=k)} "
        "id x y z vz c_disp[3]",
        "dump_modify     probes sort id format float %.17g"
        + (f" delay {start + 1}" if start else ""),   # step `start` closed the last segment
    ]
    written = False
    for r in segment:
        if r.grown:
            lines += window_lines(r.grains)
        if r.snaps:
            lines += [
                f"variable        snapfile file {r.schedule}",
                "variable        snapstep equal next(snapfile)",
                f"dump            snapshots chain custom 1 {SNAPSHOT_DUMP.format(k=k)} id x y z vz",
                "dump_modify     snapshots sort id format float %.17g every v_snapstep first no"
                + (" append yes" if written else ""),
            ]
        lines.append(f"run             {r.end - r.start}")
        if r.snaps:
            lines += ["undump          snapshots", "variable        snapfile delete"]
            written = True
    lines.append("undump          probes")
    return lines + [""]


def _pair_lines(plan: Plan, lay: Layout, style: Style) -> list[str]:
    d0, scene = lay.diameter, plan.scene
    others = [(a, b, c) for a, b, c in lay.pair_classes if c != 0]
    if scene.pair == "lepton":   # lepton takes the energy; the force is its derivative
        def law(eta):
            return f"{fmt(eta / (scene.p + 1.0))}*({fmt(d0)}-r)^{fmt(scene.p + 1.0)}"
        return [f"pair_style      lepton {fmt(d0)}",
                f'pair_coeff      * * "{law(lay.classes[0])}"',
                *[f'pair_coeff      {a} {b} "{law(lay.classes[c])}"' for a, b, c in others]]
    _, n, _ = table_span(plan, lay, style)
    table_style = "linear" if style.generous_table else scene.table_style
    cut = fmt(d0 if scene.chain is None else d0 * (1.0 - CUTOFF_SHORTFALL))
    return [f"pair_style      table {table_style} {n}",
            f"pair_coeff      * * {TABLE} {TABLE_KEYWORD} {cut}",
            *[f"pair_coeff      {a} {b} {TABLE} {table_keyword(c)} {cut}" for a, b, c in others]]


def _extra_output(plan: Plan, style: Style) -> list[str]:
    pressed = " f_press" if plan.statics.precompression > 0.0 else ""
    lines = [
        "compute         ke all ke",
        "compute         pe all pe pair",
        f"thermo_style    custom step c_ke c_pe f_gravity{pressed}",   # lammps.ENERGY_COLUMNS
        "thermo_modify   norm no format float %.17g",
        f"thermo          {style.thermo_every}",
    ]
    if style.full_dump_every:
        lines += [f"dump            everything all custom {style.full_dump_every} {FULL_DUMP} "
                  "id type x y z vx vy vz",
                  "dump_modify     everything sort id format float %.17g"]
    return lines


def setup_text(plan: Plan, lay: Layout, style: Style = TAILORED, windowed: bool = True) -> str:
    """The deck up to its first run: atoms, contact, neighbours, fixes, step,
    output. Every ``run`` prints the total energy (kinetic, pair, gravity's
    field) at its first and last step, to 17 digits (see ``energy``).
    ``windowed=False``: the whole chain integrated, whatever the scene's window."""
    scene, st = plan.scene, plan.statics
    n = plan.grains
    blocks = deck_blocks(plan) if windowed else None
    probes = " ".join(str(int(g)) for g in st.index(plan.schedule.probe_grains) + 1)
    sensors = " ".join(str(int(a)) for a in sensor_atoms(plan))
    d0 = lay.diameter
    equal = not isinstance(st.mass, np.ndarray)
    weighed = "moving" if blocks else "chain"     # a resting grain's weight changes nothing
    if equal:
        weight = st.mass * st.gravity
        gravity = f"fix             gravity {weighed} addforce 0.0 0.0 {fmt(weight)}"
    else:          # the weight of each grain, m g, and its energy, from one field
        gravity = f"fix             gravity {weighed} gravity {fmt(st.gravity)} vector 0.0 0.0 1.0"
    pressed = []
    if st.precompression > 0.0:
        pressed = [f"group           pressed id {int(st.index(1)) + 1}",
                   f"fix             press pressed addforce 0.0 0.0 {fmt(st.precompression)}"]
    if not isinstance(st.eta, np.ndarray) and equal:
        described = f"eta = {fmt(st.eta)}, m = {fmt(st.mass)}"
    elif not equal:
        described = "eta per contact, m per type"
    else:
        described = f"eta per contact, m = {fmt(st.mass)}"
    diameter = scene.diameter if st.units.system == "program" else float(np.min(st.diameters))
    lines = [
        "# granchain: vertical granular chain under gravity, impulse on the top grain",
        f"# p = {fmt(scene.p)}, {described}, "
        f"D0 = {fmt(diameter)}, g = {fmt(st.gravity)}, N = {n}, v_i = {fmt(st.velocity)}",
        *([] if st.units.system == "program" else [
            f"# run units: length {fmt(st.units.length)} m, mass {fmt(st.units.mass)} kg, "
            f"time {fmt(st.units.time)} s"]),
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
        *_pair_lines(plan, lay, style),
        # Neighbours never change: grains that are not neighbours stay beyond
        # cutoff + skin or are excluded by type. When no contact can open, the
        # list built as each segment starts holds every pair that can touch;
        # otherwise a gap wider than skin/2 rebuilds it.
        f"neighbor        {fmt(lay.skin)} bin",
        "neigh_modify    once yes" if plan.bounds.contacts_stay_closed and not style.neighbor_check
        else "neigh_modify    every 1 delay 0 check yes",
        *([f"# types cycle 1..{lay.types} down the chain and {lay.types + 1} is the floor;",
           "# only grains next to each other in the chain may touch"]
          if exclusions(plan, lay) else []),
        *[f"neigh_modify    exclude type {i} {j}" for i, j in exclusions(plan, lay)],
        "",
        f"group           chain id 1:{n}",   # atom {n + 1}, the floor, is never integrated
        "group           top id 1",
        f"group           probes id {probes}",
        f"group           sensors id {sensors}",
        *window_setup(blocks),
        gravity,
        *pressed,
        "compute         disp sensors displace/atom",
        f"velocity        top set 0.0 0.0 {fmt(st.velocity)} units box",
        "",
        f"timestep        {fmt(plan.dt)}",
        *_extra_output(plan, style),
        "",
    ]
    return "\n".join(lines)


def deck_blocks(plan: Plan) -> list[tuple[int, int]] | None:
    """The window's blocks for the deck (``model.window.blocks``), None when
    the whole chain moves from the start."""
    blocks = window.blocks(plan)
    return None if blocks[0][1] >= plan.grains else blocks


def input_text(plan: Plan, lay: Layout, style: Style = TAILORED) -> str:
    lines = [setup_text(plan, lay, style)]
    for segment in runs(plan):
        lines += segment_lines(plan, segment)
    return "\n".join(lines)


def build(plan: Plan, style: Style = TAILORED, lay: Layout | None = None) -> dict[str, str]:
    """Every file of the deck, by name."""
    lay = layout(plan) if lay is None else lay
    if plan.scene.pair == "granular":
        from . import granular
        return granular.build_files(plan, lay)
    files = {INPUT: input_text(plan, lay, style), DATA: data_text(plan, lay)}
    if plan.scene.pair == "table":
        files[TABLE] = table_text(plan, lay, style)
    files.update(schedule_files(plan))
    return files


def write(plan: Plan, folder, style: Style = TAILORED, lay: Layout | None = None) -> dict[str, str]:
    """Write the deck's files into ``folder`` (which exists); the files' text, by name."""
    files = build(plan, style, lay)
    for name, text in files.items():
        (Path(folder) / name).write_text(text)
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
