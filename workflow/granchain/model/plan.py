"""What a scene implies: ``plan(scene) -> Plan``, a pure function.

The plan is a frozen value grouped by concern:

- ``statics``: the chain's length and its equilibrium overlaps (Eq. 4);
- ``bounds``: rigorous bounds on the dynamics (the largest overlap, the
  highest frequency and the stability limit, the stiffest contact the signal
  crosses, whether contacts can open);
- ``budget``: the error budget's choice (time step, sampling, the table's
  spacing, the cross-check's tolerance) and the error predicted for each part;
- ``schedule``: where and how long to look (deepest measured grain, run length,
  probes, fit range, run segments, snapshots);
- ``travel``: arrival, peak and echo times along the chain (``travel``).

The checks that involve several inputs live here, each naming the input at
fault; inputs too extreme to plan a finite run are refused by naming the one
farthest from its default. The deck's compact geometry and the table's knots
are the deck's business (``engines.deck.layout``).

>>> from granchain import Scene, plan
>>> pl = plan(Scene(grains=400))
>>> pl.schedule.steps == round(pl.schedule.steps) and pl.budget.timestep < pl.bounds.stability_limit
True
"""

from __future__ import annotations

import contextlib
import dataclasses
import math

import numpy as np

from . import budget, contact, energy
from .chain import HERTZ_P
from .scene import MAX_GRAINS, Scene
from .travel import Travel
from .units import PROGRAM, Units, for_chain
from ..errors import InputError

# Table (at the budget's reference tolerance, see budget.table_factor): overlap
# spacing at most this fraction of the smallest overlap that carries the
# signal, so the cubic spline's error (5/384) (h/delta)**4 is ~1e-8.
TABLE_SPACING_FRACTION = 1.0 / 40.0
# contacts that open and close under a strong impulse: relative impulse error of
# one passage through the table's first interval (5e-11 keeps LAMMPS within 1e-6
# of the reference at v_i = 1e3 for p = 1.2 and 1.5)
OPENING_ERROR = 5e-11
TABLE_MARGIN = 1.05          # headroom on the (rigorous) largest-overlap bound
MAX_OVERLAP_FRACTION = 0.5   # overlaps beyond half a diameter: the model is invalid
MAX_STEPS = 1e9
STEP_LIMIT = 1.0             # a given time step must be below this fraction of 2/omega_max
FIT_FROM_FRACTION = 1.0 / 24.0   # fits start at this fraction of the measured depth
PROBES_ABOVE = 6             # probes between grain 1 and the fit range
SEGMENTS = 8                 # run segments, each with its own dump files
REFLECTION_GUARD = 1.1       # the floor's echo must stay this far (in time) from the last sample
# The leading peak's estimate from below: v_i * PEAK_PREFACTOR * p**PEAK_P_POWER
# * h**a, a = -(1/3 + 1/p)/4 (Eq. 22). Measured with the reference on 1000
# grains, v_i = 1e-3, the prefactor at the deepest probe (h ~ 800) is 1.06,
# 0.99, 0.93, 0.80, 0.65, 0.46, 0.33, 0.24 for p = 1, 1.1, 1.2, 1.5, 2, 3, 5,
# 10 (0.80 again at h = 2495 on 3000 grains, p = 1.5), above p**-0.7 at every
# p; a stronger impulse only raises it (2 to 3.7 at v_i = 1e3, where gravity
# matters less and the peak decays more slowly).
PEAK_PREFACTOR = 1.0
PEAK_P_POWER = -0.7


class _Value:
    """Equality field by field, arrays compared element by element."""

    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        for f in dataclasses.fields(self):
            if not f.compare:
                continue
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None


def _frozen_array(values, dtype=float) -> np.ndarray:
    out = np.array(values, dtype=dtype)
    out.flags.writeable = False
    return out


@dataclasses.dataclass(frozen=True, eq=False)
class Statics(_Value):
    """The chain as it is integrated, in the run's own units (``units``).

    grains: how many grains are integrated (a striker included); first_grain:
    the grain number of the first of them (0 with a striker, else 1).
    masses (grains,) and etas (grains,): each grain's mass and the constant of
    the contact below it (the floor's last); ``mass`` and ``eta`` are the same
    as one number where all are equal. gravity, precompression (a force on
    grain 1) and velocity (of the first integrated grain at t = 0). overlaps:
    the static equilibrium, contact n carrying the precompression and the
    weight of every grain above it, ``((F0 + g sum m) / eta_n)**(1/p)`` (Eq. 4);
    start: the overlaps at t = 0 (the same, but for a striker at zero overlap
    on a chain in equilibrium without it).
    """

    grains: int
    overlaps: np.ndarray
    first_grain: int = 1
    masses: np.ndarray = None
    etas: np.ndarray = None
    mass: object = None
    eta: object = None
    gravity: float = 0.0
    precompression: float = 0.0
    velocity: float = 0.0
    start: np.ndarray = None
    units: Units = PROGRAM
    diameters: np.ndarray = None

    @property
    def last_grain(self) -> int:
        """The deepest grain's number (N)."""
        return self.grains - 1 + self.first_grain

    def index(self, grain) -> np.ndarray:
        """Array index of grain numbers."""
        return np.asarray(grain) - self.first_grain


@dataclasses.dataclass(frozen=True, eq=False)
class Bounds(_Value):
    """Bounds on the dynamics.

    impulse_energy: the energy above the static chain the impulse (or the
    striker) puts in, conserved by the exact dynamics. dynamic_overlap: rigorous bound on any contact's extra compression (and
    extension), ``contact.max_dynamic_overlap``. max_overlap: the largest
    overlap the table covers, floor contact plus that bound, with
    ``TABLE_MARGIN``. omega_max: ``2 sqrt(k/m)`` at the stiffest reachable
    overlap, so ``stability_limit = 2 / omega_max``. signal_omega:
    ``sqrt(k/m)`` of the stiffest contact the measured signal crosses (the
    deepest probe's). top_period: period of the fastest signal a probe sees
    (the top contact's, or the impulse's collision time).
    contacts_stay_closed: no contact can open. strongly_nonlinear: the
    impulse's overlap bound exceeds even the floor's static overlap.
    """

    impulse_energy: float
    dynamic_overlap: float
    max_overlap: float
    omega_max: float
    stability_limit: float
    signal_omega: float
    top_period: float
    contacts_stay_closed: bool
    strongly_nonlinear: bool


@dataclasses.dataclass(frozen=True, eq=False)
class Budget(_Value):
    """The error budget's choice and predictions (see ``budget``).

    timestep: the step used (``chosen``: picked by the budget, not given);
    auto_timestep: the largest step within the budget's timestep share, at
    most ``budget.MAX_STEP_FRACTION`` of the stability limit. sample_every:
    steps between probe samples; samples_per_period: as rounded to whole steps.
    table_spacing: the overlap spacing the contact table needs (a fraction of
    the top contact's static overlap; where contacts open and close, the
    spacing whose error over one passage through the first interval is
    ``OPENING_ERROR``). crosscheck_tolerance: as given, or the engine share.
    predicted: each part's predicted error on the peak velocity.
    """

    tolerance: float
    timestep: float
    chosen: bool
    auto_timestep: float
    sample_every: int
    samples_per_period: float
    table_spacing: float
    crosscheck_tolerance: float
    predicted: dict

    def record(self, table_length: int, signal_omega: float) -> dict:
        """What a run records under ``derived.error_budget``."""
        return {
            "tolerance": self.tolerance,
            "shares": dict(budget.SHARES),
            "choice": {"timestep": self.timestep, "samples_per_period": self.samples_per_period,
                       "sample_every": self.sample_every, "table_length": table_length},
            "predicted": dict(self.predicted),
            "model": {"timestep": f"{budget.C_STEP} / p**2 * (omega dt)**2, omega = {signal_omega:.6g}",
                      "sampling": f"{budget.C_SAMPLE} * ({budget.SAMPLES_REF:g} / S)**4",
                      "engine": "measured by the cross-check in every run"},
        }


@dataclasses.dataclass(frozen=True, eq=False)
class Schedule(_Value):
    """Where and how long to look.

    auto_depth: the deepest grain whose leading peak passes before the floor's
    echo arrives; measured_depth: the depth given, else that. run_time and
    steps: until the leading peak has passed the measured depth (or the
    duration given). fit_from: the shallowest depth fitted. probe_grains:
    1-based from the top. segment_ends: last step of each run segment (on
    sample boundaries), so finished segments' dumps are read while LAMMPS
    computes the next. snapshot_steps: when the leading peak is at log-spaced
    depths. echo_time: when the floor's echo reaches the measured depth.
    """

    auto_depth: int
    measured_depth: int
    run_time: float
    steps: int
    fit_from: float
    probe_grains: np.ndarray
    segment_ends: tuple
    snapshot_steps: np.ndarray
    echo_time: float


@dataclasses.dataclass(frozen=True, eq=False)
class Plan(_Value):
    """Everything a run of ``scene`` follows, by concern (see the module)."""

    scene: Scene
    statics: Statics
    bounds: Bounds
    budget: Budget
    schedule: Schedule
    travel: Travel = dataclasses.field(compare=False, repr=False)

    @property
    def grains(self) -> int:
        return self.statics.grains

    @property
    def dt(self) -> float:
        return self.budget.timestep

    @property
    def steps(self) -> int:
        return self.schedule.steps


def plan(scene: Scene) -> Plan:
    """The plan of ``scene``; raises InputError naming the input at fault when
    the inputs together allow no valid run."""
    if not isinstance(scene, Scene):
        raise TypeError(f"plan() takes a Scene, not {type(scene).__name__}")
    chain = scene.chain
    if chain is not None:
        if scene.units != "si":
            raise InputError("units", scene.units, "a chain of real beads is given in SI: units si")
        if scene.p != HERTZ_P:
            raise InputError("p", scene.p, "beads touch by Hertz's law, p = 1.5")
        if scene.grains is not None:
            raise InputError("grains", scene.grains, "a chain of beads counts its own grains; "
                                                     "give it none")
        if chain.striker is not None and scene.v_impulse != 0.0:
            raise InputError("v_impulse", scene.v_impulse,
                             "a striker carries the impulse; give no impulse beside it")
        if not scene.compact_deck and len(chain.species()[1]) > 1:
            raise InputError("compact_deck", False, "the literal deck takes equal grains only")
        grains = chain.count
    else:
        grains = scene.grains
    if scene.pair == "granular" and chain is None:
        raise InputError("pair", "granular", "LAMMPS's granular Hertz contact needs beads of a "
                                             "material (a chain)")
    if grains is None:
        if scene.depth is None:
            raise InputError("grains", "auto", "a chain chosen from the depth needs a depth")
        grains = chain_length(scene)
    striker = chain is not None and chain.striker is not None
    if scene.gravity == 0.0 and scene.v_impulse == 0.0 and not striker:
        raise InputError("v_impulse", scene.v_impulse,
                         "a horizontal chain (gravity 0) needs an impulse > 0")
    if scene.depth is not None and scene.depth > grains:
        raise InputError("depth", scene.depth, f"expected at most grains = {grains}")
    with refusing_extremes(scene):
        return _plan(scene, _statics(scene, int(grains)))


def _collapse(values: np.ndarray):
    """One number where every value is the same (the arithmetic is then that of
    equal grains, to the bit), else the read-only array."""
    return float(values[0]) if np.all(values == values[0]) else values


def _statics(s: Scene, grains: int) -> Statics:
    """The chain in the units it is integrated in."""
    chain = s.chain
    if chain is None:
        if s.units == "si":
            units = for_chain(s.diameter, s.mass, s.gravity, s.eta, s.p)
            mass, eta = s.mass / units.mass, s.eta / units.scale_p(s.p)
            diameters = np.full(grains, s.diameter / units.length)
        else:
            units, mass, eta = PROGRAM, s.mass, s.eta
            diameters = np.full(grains, float(s.diameter))
        masses, etas = np.full(grains, float(mass)), np.full(grains, float(eta))
        first = 1
    else:
        d, _ = chain.beads()
        m_si, eta_si = chain.masses(), chain.etas()
        top = 1 if chain.striker is not None else 0
        units = for_chain(float(d[0]), float(m_si[top]), s.gravity, float(eta_si[top]), s.p)
        masses, etas = m_si / units.mass, eta_si / units.scale_p(s.p)
        if chain.striker is not None:
            d = np.concatenate([[chain.striker.diameter], d])
        diameters = d / units.length
        first = 0 if chain.striker is not None else 1
        mass, eta = _collapse(masses), _collapse(etas)
        grains = len(masses)
    if units is PROGRAM:
        gravity, f0, v = s.gravity, s.precompression, s.v_impulse
    else:
        gravity = s.gravity / units.acceleration
        f0 = s.precompression / units.force
        v = s.v_impulse / units.velocity
    if chain is not None and chain.striker is not None:
        v = chain.striker.velocity / units.velocity
    if first == 1 and not isinstance(mass, np.ndarray):
        n = np.arange(1, grains + 1, dtype=float)
        load = f0 + mass * gravity * n            # equal grains: as Eq. 4 reads, to the bit
    else:
        load = gravity * np.cumsum(masses)
        load[1 - first:] += f0                    # the precompression pushes on grain 1
    overlaps = _frozen_array(contact.portable_power(load / eta, 1.0 / s.p))
    start = overlaps
    if first == 0:                                # the striker sits on the chain at zero overlap
        rest = np.concatenate([[0.0], gravity * np.cumsum(masses[1:]) + f0])
        start = _frozen_array(contact.portable_power(rest / etas, 1.0 / s.p))
    return Statics(grains=grains, overlaps=overlaps, first_grain=first,
                   masses=_frozen_array(masses), etas=_frozen_array(etas),
                   mass=mass, eta=eta, gravity=float(gravity), precompression=float(f0),
                   velocity=float(v), start=start, units=units,
                   diameters=_frozen_array(diameters))


@contextlib.contextmanager
def refusing_extremes(scene: Scene):
    """Turn an arithmetic failure while planning ``scene`` into an InputError
    naming the input farthest from its default: inputs too extreme to plan a
    finite run."""
    try:
        yield
    except InputError:
        raise
    except (ArithmeticError, ValueError, IndexError) as exc:
        name = _most_extreme(scene)
        raise InputError(name, getattr(scene, name),
                         f"with the other inputs this gives no finite run ({exc})") from None


def _most_extreme(scene: Scene) -> str:
    """The input to name when a combination cannot be planned: the magnitude
    farthest (in decades) from its default, else the given step or duration."""
    defaults = {f.name: f.default for f in dataclasses.fields(scene)}
    decades = {n: abs(math.log10(getattr(scene, n) / defaults[n])) if getattr(scene, n) > 0 else 0.0
               for n in ("eta", "mass", "diameter", "gravity", "v_impulse")}
    name = max(decades, key=decades.get)
    if decades[name] == 0.0:
        name = next((n for n in ("timestep", "duration") if getattr(scene, n) is not None), name)
    return name


def _auto_depth(travel: Travel, grains: int) -> int:
    """Deepest grain whose leading peak passes before the floor's echo arrives."""
    def clear(h):
        return REFLECTION_GUARD * travel.peak_time(h) <= travel.echo_time(h)

    lo, hi = 1, grains
    if not clear(lo):
        return 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if clear(mid) else (lo, mid)
    return hi if clear(hi) else lo


def _plan(s: Scene, st: Statics) -> Plan:
    grains, overlaps, p, u = st.grains, st.overlaps, s.p, st.units
    top, floor = float(overlaps[0]), float(np.max(overlaps))
    to_time = 1.0 if u is PROGRAM else 1.0 / u.time      # a given step or duration, in run units

    # -- bounds
    impulse = _energy(st, p)
    dynamic = contact.max_dynamic_overlap(impulse, float(np.min(st.etas)), p)
    max_overlap = TABLE_MARGIN * (floor + dynamic)
    stiff = np.argmax(contact.stiffness(overlaps + dynamic, st.etas, p))
    k_max = float(contact.stiffness(float(overlaps[stiff]) + dynamic, float(st.etas[stiff]), p))
    omega_max = 2.0 * math.sqrt(k_max / float(np.min(st.masses)))
    stability_limit = 2.0 / omega_max
    travel = Travel(st, p)
    auto_depth = _auto_depth(travel, st.last_grain)
    depth = int(s.depth) if s.depth is not None else auto_depth
    crossed = slice(0, int(st.index(depth)) + 1)
    i = int(np.argmax(contact.stiffness(overlaps[crossed] + dynamic, st.etas[crossed], p)
                      / st.masses[crossed]))
    delta = float(overlaps[i]) + dynamic
    signal_omega = math.sqrt(float(contact.stiffness(delta, float(st.etas[i]), p))
                             / float(st.masses[i]))
    delta_top = top + dynamic
    k = float(contact.stiffness(max(delta_top, top), float(st.etas[0]), p))
    top_period = 2.0 * math.pi / math.sqrt(k / float(st.masses[0]))
    if dynamic > 0 and st.velocity > 0:
        top_period = min(top_period, 4.0 * dynamic / st.velocity)
    bounds = Bounds(impulse_energy=impulse, dynamic_overlap=dynamic, max_overlap=max_overlap,
                    omega_max=omega_max,
                    stability_limit=stability_limit, signal_omega=signal_omega,
                    top_period=top_period,
                    contacts_stay_closed=(st.gravity > 0.0 or st.precompression > 0.0)
                    and dynamic < float(np.min(st.start)),
                    strongly_nonlinear=dynamic > floor)

    # -- the checks that need the bounds
    auto_timestep = min(budget.timestep_for(signal_omega, p, s.tolerance),
                        budget.MAX_STEP_FRACTION * stability_limit)
    if s.timestep is not None and s.timestep * to_time >= STEP_LIMIT * stability_limit:
        raise InputError("timestep", s.timestep,
                         f"must be below the stability limit {stability_limit / to_time:.4g} "
                         f"(2/omega_max); the scene would choose {auto_timestep / to_time:.4g}")
    if s.depth is not None and s.duration is None and s.depth > auto_depth:
        raise InputError("depth", s.depth,
                         f"the floor's reflection reaches it before the signal has passed; "
                         f"at most {auto_depth} for {grains} grains")
    diameter = float(np.min(st.diameters))
    if not max_overlap < MAX_OVERLAP_FRACTION * diameter:
        name = "v_impulse" if s.chain is None or s.chain.striker is None else "striker.velocity"
        value = s.v_impulse if name == "v_impulse" else s.chain.striker.velocity
        raise InputError(name, value,
                         f"overlaps would reach {max_overlap * u.length / _length(u):.3g}, beyond "
                         f"the model's validity (less than half the diameter, "
                         f"{MAX_OVERLAP_FRACTION * diameter * u.length / _length(u):g})")
    dt = s.timestep * to_time if s.timestep is not None else auto_timestep
    run_time = (s.duration * to_time if s.duration is not None
                else REFLECTION_GUARD * travel.peak_time(depth))
    steps = max(1, int(math.ceil(run_time / dt)))
    if steps > MAX_STEPS:
        name = "timestep" if s.timestep is not None else "duration"
        raise InputError(name, getattr(s, name),
                         f"the run would take {steps:.3g} steps; at most {MAX_STEPS:g}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"time step {dt}")
    eta_max = float(np.max(st.etas))
    with np.errstate(over="ignore"):   # the table's largest entries must be numbers
        ends = (contact.energy(max_overlap, eta_max, p), contact.force(max_overlap, eta_max, p))
    if not np.isfinite(ends).all():
        raise OverflowError("the contact energy overflows at the largest overlap")

    # -- budget
    samples_target = (s.samples_per_period if s.samples_per_period is not None
                      else budget.samples_for(s.tolerance))
    sample_every = max(1, int(top_period / samples_target / dt))
    factor = budget.table_factor(s.tolerance)
    if bounds.strongly_nonlinear:
        table_spacing = factor * dynamic * OPENING_ERROR ** (1.0 / (s.p + 1.0))
    else:
        table_spacing = factor * TABLE_SPACING_FRACTION * top if top > 0 else math.inf
    check = (s.crosscheck_tolerance if s.crosscheck_tolerance is not None
             else budget.engine_allowance(s.tolerance))
    samples = top_period / (sample_every * dt)   # as rounded to whole steps
    e_step = budget.timestep_error(signal_omega, dt, s.p)
    e_sample = budget.sampling_error(samples)
    plan_budget = Budget(
        tolerance=s.tolerance, timestep=dt, chosen=s.timestep is None, auto_timestep=auto_timestep,
        sample_every=sample_every, samples_per_period=samples, table_spacing=table_spacing,
        crosscheck_tolerance=check,
        predicted={"timestep": e_step, "sampling": e_sample, "engine_allowance": check,
                   "total": e_step + e_sample + check})

    # -- schedule
    fit_from = float(max(10, round(FIT_FROM_FRACTION * depth)))
    lo = min(fit_from, depth)
    above = np.geomspace(1, lo, PROBES_ABOVE + 1)[:-1] if lo > 1 else np.zeros(0)
    fitted = np.geomspace(lo, depth, int(s.probes))
    probe_grains = np.unique(np.round(np.concatenate([above, fitted])).astype(int))
    if st.first_grain == 0:                       # the striker is grain 0
        probe_grains = np.concatenate([[0], probe_grains])
    samples_in_run = steps // sample_every
    count = max(1, min(SEGMENTS, samples_in_run // 50))
    ends = [round(samples_in_run * (i + 1) / count) * sample_every for i in range(count - 1)]
    segment_ends = tuple(int(e) for e in ends if 0 < e < steps) + (steps,)
    if s.snapshots == 0:
        snapshot_steps = np.zeros(0, dtype=int)
    else:
        depths = np.geomspace(max(2.0, depth / 100.0), depth, int(s.snapshots))
        snapshot_steps = np.unique(np.clip(np.array(
            [round(min(travel.peak_time(h) / REFLECTION_GUARD, run_time) / dt) for h in depths],
            dtype=int), 1, steps))
    schedule = Schedule(auto_depth=auto_depth, measured_depth=depth, run_time=run_time,
                        steps=steps, fit_from=fit_from,
                        probe_grains=_frozen_array(probe_grains, int),
                        segment_ends=segment_ends,
                        snapshot_steps=_frozen_array(snapshot_steps, int),
                        echo_time=travel.echo_time(depth))
    return Plan(scene=s, statics=st, bounds=bounds, budget=plan_budget, schedule=schedule,
                travel=travel)


def peak_estimate(v_impulse: float, p: float, h) -> np.ndarray:
    """Estimate from below of the leading velocity peak at depth ``h`` (grains
    from the top, h >= 1) after an impulse ``v_impulse`` on grain 1:
    ``v_i * PEAK_PREFACTOR * p**PEAK_P_POWER * h**(-(1/3 + 1/p)/4)`` (the weak
    law, Eq. 22, with a prefactor measured below the reference's at every p),
    never above the impulse. Strong impulses decay more slowly, so this only
    errs low for them."""
    h = np.maximum(np.asarray(h, dtype=float), 1.0)
    a = -(1.0 / 3.0 + 1.0 / p) / 4.0
    return np.minimum(v_impulse, v_impulse * PEAK_PREFACTOR * p ** PEAK_P_POWER * h ** a)


def smallest_peak(pl: Plan) -> float | None:
    """The plan's estimate (``peak_estimate``) of the smallest leading peak its
    probes see: the deepest probe's whose peak passes within the run
    (``travel.peak_time``, a slow bound), depth counted from the first grain
    that moves. A probe the front reaches before the run ends but its peak
    does not records less than its peak; the cross-check's own verdict, from
    what the probes did record, covers those. None without an impulse."""
    v = pl.statics.velocity
    if not v > 0.0:
        return None
    grains = pl.schedule.probe_grains
    passed = [g for g in grains if pl.travel.peak_time(g - pl.statics.first_grain)
              <= pl.schedule.run_time]
    h = np.array(passed or [pl.statics.first_grain], dtype=float) - pl.statics.first_grain + 1
    return float(np.min(peak_estimate(v, pl.scene.p, h)))


def _length(u: Units) -> float:
    """The unit lengths are reported in: the run's own for program units, metres for SI."""
    return u.length if u is PROGRAM else 1.0


def _energy(st: Statics, p: float) -> float:
    """The energy the impulse puts in above the static chain: the first grain's
    kinetic energy, and with a striker the contact energy of its start (the
    striker's weight is not yet carried)."""
    kinetic = 0.5 * (st.mass if not isinstance(st.mass, np.ndarray) else float(st.masses[0])) \
        * st.velocity ** 2
    if st.first_grain == 1:
        return kinetic
    d = st.start - st.overlaps
    return kinetic + float(np.sum(energy.contact_excess_energy(st.overlaps, d, st.etas, p)))


def chain_length(scene: Scene) -> int:
    """Fewest grains whose floor echo stays out of the measurement down to
    ``scene.depth`` (the scene's other inputs as given)."""
    depth = int(scene.depth)

    def reaches(n: int) -> bool:
        try:
            trial = plan(dataclasses.replace(scene, grains=n, depth=None, duration=None))
        except InputError:
            return False
        return trial.schedule.auto_depth >= depth

    if reaches(depth):
        return depth
    lo, hi = depth, 2 * depth          # lo is too short, hi is tried next
    while not reaches(hi):
        lo, hi = hi, 2 * hi
        if hi > MAX_GRAINS:
            raise InputError("depth", depth, f"needs a chain longer than {MAX_GRAINS} grains")
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if reaches(mid) else (mid, hi)
    return hi
