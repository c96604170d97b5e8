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

from . import budget, contact
from .scene import MAX_GRAINS, Scene
from .travel import Travel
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
    """The chain at rest: ``grains`` N and the equilibrium overlap of contacts
    1..N (the floor's last), ``(m g n / eta)**(1/p)`` (Eq. 4)."""

    grains: int
    overlaps: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class Bounds(_Value):
    """Bounds on the dynamics.

    dynamic_overlap: rigorous bound on any contact's extra compression (and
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
    grains = scene.grains
    if grains is None:
        if scene.depth is None:
            raise InputError("grains", "auto", "a chain chosen from the depth needs a depth")
        grains = chain_length(scene)
    if scene.gravity == 0.0 and scene.v_impulse == 0.0:
        raise InputError("v_impulse", scene.v_impulse,
                         "a horizontal chain (gravity 0) needs an impulse > 0")
    if scene.depth is not None and scene.depth > grains:
        raise InputError("depth", scene.depth, f"expected at most grains = {grains}")
    with refusing_extremes(scene):
        return _plan(scene, int(grains))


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


def _plan(s: Scene, grains: int) -> Plan:
    n = np.arange(1, grains + 1, dtype=float)
    overlaps = _frozen_array((s.mass * s.gravity * n / s.eta) ** (1.0 / s.p))
    top, floor = float(overlaps[0]), float(overlaps[-1])

    # -- bounds
    dynamic = contact.max_dynamic_overlap(0.5 * s.mass * s.v_impulse ** 2, s.eta, s.p)
    max_overlap = TABLE_MARGIN * (floor + dynamic)
    omega_max = 2.0 * math.sqrt(float(contact.stiffness(floor + dynamic, s.eta, s.p)) / s.mass)
    stability_limit = 2.0 / omega_max
    travel = Travel(s, overlaps)
    auto_depth = _auto_depth(travel, grains)
    depth = int(s.depth) if s.depth is not None else auto_depth
    delta = float(overlaps[depth - 1]) + dynamic
    signal_omega = math.sqrt(float(contact.stiffness(delta, s.eta, s.p)) / s.mass)
    delta_top = top + dynamic
    k = float(contact.stiffness(max(delta_top, top), s.eta, s.p))
    top_period = 2.0 * math.pi / math.sqrt(k / s.mass)
    if dynamic > 0 and s.v_impulse > 0:
        top_period = min(top_period, 4.0 * dynamic / s.v_impulse)
    bounds = Bounds(dynamic_overlap=dynamic, max_overlap=max_overlap, omega_max=omega_max,
                    stability_limit=stability_limit, signal_omega=signal_omega,
                    top_period=top_period,
                    contacts_stay_closed=s.gravity > 0.0 and dynamic < top,
                    strongly_nonlinear=dynamic > floor)

    # -- the checks that need the bounds
    auto_timestep = min(budget.timestep_for(signal_omega, s.p, s.tolerance),
                        budget.MAX_STEP_FRACTION * stability_limit)
    if s.timestep is not None and s.timestep >= STEP_LIMIT * stability_limit:
        raise InputError("timestep", s.timestep,
                         f"must be below the stability limit {stability_limit:.4g} "
                         f"(2/omega_max); the scene would choose {auto_timestep:.4g}")
    if s.depth is not None and s.duration is None and s.depth > auto_depth:
        raise InputError("depth", s.depth,
                         f"the floor's reflection reaches it before the signal has passed; "
                         f"at most {auto_depth} for {grains} grains")
    if not max_overlap < MAX_OVERLAP_FRACTION * s.diameter:
        raise InputError("v_impulse", s.v_impulse,
                         f"overlaps would reach {max_overlap:.3g}, beyond the model's "
                         f"validity (less than half the diameter, {MAX_OVERLAP_FRACTION * s.diameter:g})")
    dt = s.timestep if s.timestep is not None else auto_timestep
    run_time = s.duration if s.duration is not None else REFLECTION_GUARD * travel.peak_time(depth)
    steps = max(1, int(math.ceil(run_time / dt)))
    if steps > MAX_STEPS:
        name = "timestep" if s.timestep is not None else "duration"
        raise InputError(name, getattr(s, name),
                         f"the run would take {steps:.3g} steps; at most {MAX_STEPS:g}")
    if not (math.isfinite(dt) and dt > 0):
        raise ValueError(f"time step {dt}")
    with np.errstate(over="ignore"):   # the table's largest entries must be numbers
        ends = (contact.energy(max_overlap, s.eta, s.p), contact.force(max_overlap, s.eta, s.p))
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
    return Plan(scene=s, statics=Statics(grains=grains, overlaps=overlaps), bounds=bounds,
                budget=plan_budget, schedule=schedule, travel=travel)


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
