"""A scene: every input of one run, checked once, with what it implies.

The chain is vertical, grain 1 at the top, depth measured downward in grains.
Contact ``n`` sits below grain ``n``; contact ``N`` presses on the fixed floor.
Inputs are in the paper's program units (length 1e-5 m, mass 2.36e-5 kg,
time 1.0102e-3 s, so ``g = 1``). Derived values are properties, and
``Scene.derived()`` lists every one that the run records.

>>> from workflow.scene import Scene
>>> s = Scene(grains=1000, v_impulse=1e-3)
>>> round(float(s.static_overlaps[-1]), 4)  # floor contact, Eq. 4
0.3149
"""

from __future__ import annotations

import dataclasses
import math
from functools import cached_property

import numpy as np

from . import budget, contact, theory
from .errors import InputError
from .fits import MIN_POINTS as FIT_MIN_POINTS

ENGINES = ("lammps", "reference")
TABLE_STYLES = ("spline", "linear")
TABLE_SPACINGS = ("rsq", "r")   # knots of the written table: even in r**2 or in r
PAIRS = ("table", "lepton")     # tabulated contact, or the analytic expression
# Table (at the budget's reference tolerance, see budget.table_factor): overlap
# spacing at most this fraction of the smallest overlap that carries the
# signal, so the cubic spline's error (5/384) (h/delta)**4 is ~1e-8.
TABLE_SPACING_FRACTION = 1.0 / 40.0
# contacts that open and close under a strong impulse: relative impulse error of
# one passage through the table's first interval (5e-11 keeps LAMMPS within 1e-6
# of the reference at v_i = 1e3 for p = 1.2 and 1.5)
OPENING_ERROR = 5e-11
MAX_TABLE_POINTS = 2_000_000
TABLE_MARGIN = 1.05          # headroom on the (rigorous) largest-overlap bound
COMPACT_DIAMETER = 1.5       # compact deck: contact distance / max_overlap
COMPACT_TYPES = 6            # compact deck: atom types cycled down the chain
# LAMMPS splines F(r)/r against r**2 at run time; where r is small (a compact
# deck) that function is steep, so its knots must be close relative to r**2.
RSQ_RELATIVE_SPACING = 1.0 / 400.0
COMPACT_SKIN = 0.1           # compact deck: neighbour skin / max_overlap
MAX_OVERLAP_FRACTION = 0.5   # overlaps beyond half a diameter: the model is invalid
MAX_P = 10.0                 # contact exponents beyond this overflow the tables
MAX_GRAINS = 1_000_000
MAX_SAMPLED = 10_000         # probes, snapshots
MAX_STEPS = 1e9
MAGNITUDES = (1e-100, 1e100)  # eta, mass, diameter, gravity, v_impulse
# the weak leading peak trails the linear sound front by ~0.5 h**(1/3) grains
# (measured, p = 3/2, 3000 grains); planned with four times that
PEAK_LAG_GRAINS = 2.0
FIT_FROM_FRACTION = 1.0 / 24.0   # fits start at this fraction of the measured depth
PROBES_ABOVE = 6             # probes between grain 1 and the fit range
SEGMENTS = 8                 # run segments, each with its own dump files
REFLECTION_GUARD = 1.1       # the floor's echo must stay this far (in time) from the last sample


def _finite(name, value, *, positive=False, nonnegative=False, integer=False, span=None):
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(name, value, "expected a number")
    if not math.isfinite(value):
        raise InputError(name, value, "expected a finite number")
    if span is not None and value != 0 and not span[0] <= abs(value) <= span[1]:
        raise InputError(name, value, f"expected a magnitude from {span[0]:g} to {span[1]:g}")
    if integer and int(value) != value:
        raise InputError(name, value, "expected a whole number")
    if positive and not value > 0:
        raise InputError(name, value, "expected a number > 0")
    if nonnegative and not value >= 0:
        raise InputError(name, value, "expected a number >= 0")


@dataclasses.dataclass(frozen=True)
class Scene:
    """Every input of one run of the vertical chain.

    p, eta: contact law ``F = eta * delta**p``. mass, diameter: the equal grains.
    gravity: ``g`` (0 is the horizontal chain). grains: ``N``, the chain's length.
    v_impulse: velocity given to grain 1, downward. timestep, duration, depth
    (deepest measured grain): ``None`` lets the scene choose (see ``derived``).
    probes: probe grains log-spaced over the fit range (a few more sit above it).
    snapshots: whole-chain velocity snapshots, when the leading peak is at
    log-spaced depths. table_points / table_style / table_spacing:
    the LAMMPS table (``None`` chooses the length). pair: ``table`` or
    ``lepton`` (the analytic law, no table; slower). engine: ``lammps``
    (cross-checked against the reference) or ``reference`` alone.
    tolerance: the error budget, relative error allowed on peak velocity; the
    scene picks the step, table and sampling that meet it (see ``budget``).
    crosscheck_tolerance: the largest allowed ``max|dv| / max|v|`` at a probe
    (``None``: the budget's engine share). samples_per_period: probe samples
    per period of the top contact (``None``: from the budget). compact_deck:
    write the deck with contact distance ``deck_diameter`` instead of
    ``diameter`` (see there). ``grains=None`` with a ``depth`` makes the chain
    just long enough for the floor's echo to stay out of the measurement.
    """

    p: float = 1.5
    eta: float = 5657.0
    mass: float = 1.0
    diameter: float = 100.0
    gravity: float = 1.0
    grains: int | None = 3000
    v_impulse: float = 1e-3
    timestep: float | None = None
    duration: float | None = None
    depth: int | None = None
    probes: int = 24
    snapshots: int = 32
    table_points: int | None = None
    table_style: str = "spline"
    engine: str = "lammps"
    crosscheck_tolerance: float | None = None
    compact_deck: bool = True
    tolerance: float = budget.TOLERANCE
    samples_per_period: float | None = None
    table_spacing: str = "rsq"
    pair: str = "table"

    def __post_init__(self):
        _finite("tolerance", self.tolerance, positive=True)
        if not 1e-9 <= self.tolerance <= 0.1:
            raise InputError("tolerance", self.tolerance, "expected 1e-9 to 0.1")
        if self.samples_per_period is not None:
            _finite("samples_per_period", self.samples_per_period, positive=True)
            if not 4 <= self.samples_per_period <= 10_000:
                raise InputError("samples_per_period", self.samples_per_period,
                                 "expected 4 to 10000")
        if self.table_spacing not in TABLE_SPACINGS:
            raise InputError("table_spacing", self.table_spacing,
                             f"expected one of {', '.join(TABLE_SPACINGS)}")
        if self.pair not in PAIRS:
            raise InputError("pair", self.pair, f"expected one of {', '.join(PAIRS)}")
        if self.grains is None:
            if self.depth is None:
                raise InputError("grains", "auto", "a chain chosen from the depth needs a depth")
            _finite("depth", self.depth, positive=True, integer=True)
            object.__setattr__(self, "grains", chain_length(self))
        _finite("p", self.p, positive=True)
        if not 1.0 <= self.p <= MAX_P:
            raise InputError("p", self.p, f"expected 1 <= p <= {MAX_P:g} (for p < 1 the contact "
                                          "stiffness is unbounded at contact)")
        for name in ("eta", "mass", "diameter"):
            _finite(name, getattr(self, name), positive=True, span=MAGNITUDES)
        _finite("gravity", self.gravity, nonnegative=True, span=MAGNITUDES)
        _finite("grains", self.grains, positive=True, integer=True)
        if self.grains > MAX_GRAINS:
            raise InputError("grains", self.grains, f"expected at most {MAX_GRAINS}")
        _finite("v_impulse", self.v_impulse, nonnegative=True, span=MAGNITUDES)
        _finite("probes", self.probes, positive=True, integer=True)
        if self.probes < FIT_MIN_POINTS:
            raise InputError("probes", self.probes,
                             f"expected at least {FIT_MIN_POINTS} (a fit needs that many points)")
        if self.probes > MAX_SAMPLED:
            raise InputError("probes", self.probes, f"expected at most {MAX_SAMPLED}")
        _finite("snapshots", self.snapshots, nonnegative=True, integer=True)
        if self.snapshots > MAX_SAMPLED:
            raise InputError("snapshots", self.snapshots, f"expected at most {MAX_SAMPLED}")
        if self.crosscheck_tolerance is not None:
            _finite("crosscheck_tolerance", self.crosscheck_tolerance, positive=True)
            object.__setattr__(self, "crosscheck_tolerance", float(self.crosscheck_tolerance))
        for name in ("p", "eta", "mass", "diameter", "gravity", "v_impulse", "tolerance"):
            object.__setattr__(self, name, float(getattr(self, name)))
        object.__setattr__(self, "grains", int(self.grains))
        object.__setattr__(self, "probes", int(self.probes))
        object.__setattr__(self, "snapshots", int(self.snapshots))
        if self.engine not in ENGINES:
            raise InputError("engine", self.engine, f"expected one of {', '.join(ENGINES)}")
        if self.table_style not in TABLE_STYLES:
            raise InputError("table_style", self.table_style,
                             f"expected one of {', '.join(TABLE_STYLES)}")
        if self.gravity == 0.0 and self.v_impulse == 0.0:
            raise InputError("v_impulse", self.v_impulse,
                             "a horizontal chain (gravity 0) needs an impulse > 0")
        if self.timestep is not None:
            _finite("timestep", self.timestep, positive=True)
            object.__setattr__(self, "timestep", float(self.timestep))
        if self.duration is not None:
            _finite("duration", self.duration, positive=True)
            object.__setattr__(self, "duration", float(self.duration))
        if self.table_points is not None:
            _finite("table_points", self.table_points, integer=True)
            if not 100 <= self.table_points <= 5_000_000:
                raise InputError("table_points", self.table_points, "expected 100 to 5000000")
            object.__setattr__(self, "table_points", int(self.table_points))
        if self.depth is not None:
            _finite("depth", self.depth, positive=True, integer=True)
            object.__setattr__(self, "depth", int(self.depth))
            if self.depth > self.grains:
                raise InputError("depth", self.depth, f"expected at most grains = {self.grains}")
        try:
            self._check_plan()
        except InputError:
            raise
        except (ArithmeticError, ValueError, IndexError) as exc:   # inputs too extreme to plan a run
            name = self._most_extreme()
            raise InputError(name, getattr(self, name),
                             f"with the other inputs this gives no finite run ({exc})") from None

    def _check_plan(self):
        """Refuse a run that would be unstable, reach beyond the model, or take too
        long; and make sure every derived value can be computed."""
        if self.timestep is not None and self.timestep >= self.stability_limit:
            raise InputError("timestep", self.timestep,
                             f"must be below the stability limit {self.stability_limit:.4g} "
                             f"(2/omega_max); the scene would choose {self.auto_timestep:.4g}")
        if self.depth is not None and self.duration is None and self.depth > self.auto_depth:
            raise InputError("depth", self.depth,
                             f"the floor's reflection reaches it before the signal has passed; "
                             f"at most {self.auto_depth} for {self.grains} grains")
        if not self.max_overlap < MAX_OVERLAP_FRACTION * self.diameter:
            raise InputError("v_impulse", self.v_impulse,
                             f"overlaps would reach {self.max_overlap:.3g}, beyond the model's "
                             f"validity (less than half the diameter, {MAX_OVERLAP_FRACTION * self.diameter:g})")
        steps = self.steps
        if steps > MAX_STEPS:
            name = "timestep" if self.timestep is not None else "duration"
            raise InputError(name, getattr(self, name),
                             f"the run would take {steps:.3g} steps; at most {MAX_STEPS:g}")
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"time step {self.dt}")
        with np.errstate(over="ignore"):   # the table's largest entries must be numbers
            ends = (contact.energy(self.max_overlap, self.eta, self.p),
                    contact.force(self.max_overlap, self.eta, self.p))
        if not np.isfinite(ends).all():
            raise OverflowError("the contact energy overflows at the largest overlap")
        # the plan's other parts (snapshot steps follow from the same peak times as the run)
        for name in ("table_length", "sample_every", "segment_ends", "probe_grains"):
            getattr(self, name)
        self.error_budget()

    def _most_extreme(self) -> str:
        """The input to name when a combination cannot be planned: the magnitude
        farthest (in decades) from its default, else the given step or duration."""
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        decades = {n: abs(math.log10(getattr(self, n) / defaults[n])) if getattr(self, n) > 0 else 0.0
                   for n in ("eta", "mass", "diameter", "gravity", "v_impulse")}
        name = max(decades, key=decades.get)
        if decades[name] == 0.0:
            name = next((n for n in ("timestep", "duration") if getattr(self, n) is not None), name)
        return name

    def replace(self, **changes) -> "Scene":
        """A copy with some inputs changed (checked again)."""
        return dataclasses.replace(self, **changes)

    def inputs(self) -> dict:
        return dataclasses.asdict(self)

    # -- statics (Eq. 4) -------------------------------------------------
    @cached_property
    def static_overlaps(self) -> np.ndarray:
        """Equilibrium overlap of contact n (n = 1..N, N is the floor): (m g n / eta)**(1/p)."""
        n = np.arange(1, self.grains + 1, dtype=float)
        return (self.mass * self.gravity * n / self.eta) ** (1.0 / self.p)

    @cached_property
    def deck_diameter(self) -> float:
        """Contact distance written into the deck.

        The diameter enters Eq. 1 only through the overlap ``D0 - (z_{n+1} - z_n)``:
        shifting grain n by ``(n - 1)(D0 - D0')`` maps a chain of diameter D0 onto
        one of diameter D0' with the same overlaps, forces and motion, exactly.
        LAMMPS stores absolute coordinates and rounds every position update to
        an ulp of them, a noise that grows with the chain's extent (a 3000-grain
        chain of D0 = 100 spans 3e5, and its rounding alone puts LAMMPS 1e-4
        away from the reference). With ``compact_deck`` the deck uses
        ``D0' = 1.5 * max_overlap``; grains then sit closer than a contact
        distance to their second neighbours, which ``deck_types`` keeps apart.
        """
        if not self.compact_deck:
            return self.diameter
        return min(self.diameter, COMPACT_DIAMETER * self.max_overlap)

    @property
    def deck_types(self) -> int:
        """Atom types cycled down the chain: grain n has type ``(n - 1) % K + 1``.

        Only types adjacent in the cycle interact (the deck excludes every
        other pair from the neighbour list), so the nearest same-class pair
        beyond a contact is K - 1 grains apart: at least
        ``(K - 1)(D0' - max_overlap)``, beyond the cutoff plus skin.
        """
        return COMPACT_TYPES if self.deck_diameter < self.diameter else 1

    @property
    def deck_skin(self) -> float:
        """Neighbour skin: any gap wider than skin/2 triggers a (cheap) rebuild."""
        if self.deck_types > 1:
            return COMPACT_SKIN * self.max_overlap
        return 0.25 * self.deck_diameter

    @cached_property
    def static_positions(self) -> np.ndarray:
        """Equilibrium depth coordinate, as written in the deck, of grains 1..N and
        the floor (N + 1 values), for the contact distance ``deck_diameter``.

        The chain is centred on zero: rounding of a coordinate is half an ulp
        of its magnitude, so centring halves the largest one.
        """
        gaps = self.deck_diameter - self.static_overlaps
        z = np.concatenate([[0.0], np.cumsum(gaps)])
        return z - np.round(0.5 * z[-1])

    # -- dynamics bounds -------------------------------------------------
    @cached_property
    def dynamic_overlap(self) -> float:
        """Bound on the extra compression of any contact (see contact.max_dynamic_overlap)."""
        budget = 0.5 * self.mass * self.v_impulse ** 2
        return contact.max_dynamic_overlap(budget, self.eta, self.p)

    @cached_property
    def max_overlap(self) -> float:
        """Largest overlap the table covers: floor contact plus the dynamic bound, with margin."""
        return TABLE_MARGIN * (float(self.static_overlaps[-1]) + self.dynamic_overlap)

    @cached_property
    def omega_max(self) -> float:
        """Highest normal-mode frequency, 2 sqrt(k_max / m), at the stiffest overlap reachable."""
        delta = float(self.static_overlaps[-1]) + self.dynamic_overlap
        return 2.0 * math.sqrt(float(contact.stiffness(delta, self.eta, self.p)) / self.mass)

    @property
    def stability_limit(self) -> float:
        return 2.0 / self.omega_max

    @cached_property
    def signal_omega(self) -> float:
        """sqrt(k/m) of the stiffest contact the measured signal crosses: the
        deepest probe's static overlap plus the impulse's dynamic bound."""
        delta = float(self.static_overlaps[self.measured_depth - 1]) + self.dynamic_overlap
        return math.sqrt(float(contact.stiffness(delta, self.eta, self.p)) / self.mass)

    @property
    def auto_timestep(self) -> float:
        """The largest step within the budget's timestep share, at most
        ``budget.MAX_STEP_FRACTION`` of the stability limit."""
        return min(budget.timestep_for(self.signal_omega, self.p, self.tolerance),
                   budget.MAX_STEP_FRACTION * self.stability_limit)

    @property
    def check_tolerance(self) -> float:
        """The cross-check's tolerance: as given, or the budget's engine share."""
        if self.crosscheck_tolerance is not None:
            return self.crosscheck_tolerance
        return budget.engine_allowance(self.tolerance)

    @property
    def samples(self) -> float:
        """Probe samples per period of the top contact."""
        if self.samples_per_period is not None:
            return self.samples_per_period
        return budget.samples_for(self.tolerance)

    def error_budget(self) -> dict:
        """The budget, the choice made from it and the error predicted for each part."""
        e_step = budget.timestep_error(self.signal_omega, self.dt, self.p)
        samples = self.top_period / (self.sample_every * self.dt)   # as rounded to whole steps
        e_sample = budget.sampling_error(samples)
        allowance = self.check_tolerance
        return {
            "tolerance": self.tolerance,
            "shares": dict(budget.SHARES),
            "choice": {"timestep": self.dt, "samples_per_period": samples,
                       "sample_every": self.sample_every, "table_length": self.table_length},
            "predicted": {"timestep": e_step, "sampling": e_sample, "engine_allowance": allowance,
                          "total": e_step + e_sample + allowance},
            "model": {"timestep": f"{budget.C_STEP} / p**2 * (omega dt)**2, omega = {self.signal_omega:.6g}",
                      "sampling": f"{budget.C_SAMPLE} * ({budget.SAMPLES_REF:g} / S)**4",
                      "engine": "measured by the cross-check in every run"},
        }

    @property
    def dt(self) -> float:
        return self.timestep if self.timestep is not None else self.auto_timestep

    @property
    def contacts_stay_closed(self) -> bool:
        """No contact can open: the bound on |change of overlap| (it holds for
        compression and extension alike) is below the smallest static overlap."""
        return self.gravity > 0.0 and self.dynamic_overlap < float(self.static_overlaps[0])

    # -- table -----------------------------------------------------------
    @property
    def strongly_nonlinear(self) -> bool:
        """The impulse's overlap bound exceeds even the floor's static overlap:
        contacts open and close all down the chain."""
        return self.dynamic_overlap > float(self.static_overlaps[-1])

    @cached_property
    def table_spacing_target(self) -> float:
        """Overlap spacing the table needs.

        Otherwise a fraction of the top contact's static overlap, the smallest
        one that carries the signal. In the strongly nonlinear regime grains
        pass through overlaps near 0, where F = eta delta**p is not smooth and
        the spline misses it over one knot interval h: an impulse error
        ~ (h / delta_dyn)**(p + 1) relative, kept to OPENING_ERROR.
        """
        factor = budget.table_factor(self.tolerance)
        if self.strongly_nonlinear:
            return factor * self.dynamic_overlap * OPENING_ERROR ** (1.0 / (self.p + 1.0))
        top = float(self.static_overlaps[0])
        return factor * TABLE_SPACING_FRACTION * top if top > 0 else math.inf

    @cached_property
    def table_length(self) -> int:
        """Knots, evenly spaced in r**2 from ``(D0' - max_overlap)**2`` to ``D0'**2``.

        An r**2 step dg is dr = dg / 2r in r: coarsest at the deepest overlap,
        finest at contact. The step meets ``table_spacing_target`` where it
        matters (at the deepest overlap for the static chain, measured to leave
        LAMMPS at its rounding floor; at contact where contacts open), and
        ``RSQ_RELATIVE_SPACING`` relative to the smallest r**2.
        """
        if self.table_points is not None:
            return self.table_points
        d0 = self.deck_diameter
        r_lo = d0 - self.max_overlap
        where = d0 if self.strongly_nonlinear else r_lo
        dg = min(r_lo * r_lo * RSQ_RELATIVE_SPACING * budget.table_factor(self.tolerance), 2.0 * where * self.table_spacing_target)
        n = math.ceil((d0 * d0 - r_lo * r_lo) / dg) + 1
        return int(min(max(n, 1000), MAX_TABLE_POINTS))

    # -- where and how long to look --------------------------------------
    @cached_property
    def sound_speed(self) -> np.ndarray:
        """Long-wave speed at each contact, grains per unit time: sqrt(k_n / m)."""
        return np.sqrt(contact.stiffness(self.static_overlaps, self.eta, self.p) / self.mass)

    def arrival_times(self, speed_factor: float = 1.0, v_grain: float | None = None) -> np.ndarray:
        """Time for the leading signal to reach depth 0..N: each grain is crossed at
        the larger of the local sound speed and the solitary-wave speed (of a
        grain moving at ``v_grain``, by default the impulse)."""
        v_grain = self.v_impulse if v_grain is None else v_grain
        key = (speed_factor, v_grain)
        cache = self.__dict__.setdefault("_arrivals", {})
        if key not in cache:
            solitary = theory.solitary_speed(v_grain, self.p, self.eta, self.mass)
            speed = speed_factor * np.maximum(self.sound_speed, solitary)
            cache[key] = np.concatenate([[0.0], np.cumsum(1.0 / speed)])
        return cache[key]

    def travel_time(self, h, speed_factor: float = 1.0, v_grain: float | None = None) -> float:
        """Time for the leading signal to reach depth h (see arrival_times)."""
        times = self.arrival_times(speed_factor, v_grain)
        return float(np.interp(h, np.arange(len(times)), times))

    def peak_time(self, h) -> float:
        """Planning estimate of when the leading peak has passed depth h.

        The slow bound: half the impulse for the soliton, and for the linear
        wave the leading lobe trailing the sound front by PEAK_LAG_GRAINS
        * h**(1/3) grains (its width grows as h**(1/3), Eq. 25) at the local
        sound speed.
        """
        t = self.travel_time(h, v_grain=0.5 * self.v_impulse)
        if self.gravity > 0.0:
            c = float(np.interp(h, np.arange(1, self.grains + 1), self.sound_speed))
            t += PEAK_LAG_GRAINS * (h + 1.0) ** (1.0 / 3.0) / c
        return t

    def echo_time(self, h) -> float:
        """Earliest time anything reflected by the floor can be back at depth h (fast bound)."""
        fast = dict(speed_factor=1.2)
        return 2.0 * self.travel_time(self.grains, **fast) - self.travel_time(h, **fast)

    @cached_property
    def auto_depth(self) -> int:
        """Deepest grain whose leading peak passes before the floor's echo arrives."""
        lo, hi = 1, self.grains
        if REFLECTION_GUARD * self.peak_time(lo) > self.echo_time(lo):
            return 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            ok = REFLECTION_GUARD * self.peak_time(mid) <= self.echo_time(mid)
            lo, hi = (mid, hi) if ok else (lo, mid)
        return hi if REFLECTION_GUARD * self.peak_time(hi) <= self.echo_time(hi) else lo

    @property
    def measured_depth(self) -> int:
        return self.depth if self.depth is not None else self.auto_depth

    @property
    def run_time(self) -> float:
        if self.duration is not None:
            return self.duration
        return REFLECTION_GUARD * self.peak_time(self.measured_depth)

    @property
    def steps(self) -> int:
        return max(1, int(math.ceil(self.run_time / self.dt)))

    @property
    def fit_from(self) -> float:
        """Shallowest depth fitted: past the impulse's transient near the top."""
        return float(max(10, round(FIT_FROM_FRACTION * self.measured_depth)))

    @cached_property
    def probe_grains(self) -> np.ndarray:
        """Probe grains, 1-based from the top: ``probes`` log-spaced over the fit
        range (fit_from to the measured depth) and PROBES_ABOVE above it."""
        depth = self.measured_depth
        lo = min(self.fit_from, depth)
        above = np.geomspace(1, lo, PROBES_ABOVE + 1)[:-1] if lo > 1 else np.zeros(0)
        fitted = np.geomspace(lo, depth, self.probes)
        return np.unique(np.round(np.concatenate([above, fitted])).astype(int))

    @cached_property
    def top_period(self) -> float:
        """Period of the fastest signal a probe sees: the top contact's, or the
        impulse's collision time."""
        delta = float(self.static_overlaps[0]) + self.dynamic_overlap
        k = float(contact.stiffness(max(delta, float(self.static_overlaps[0])), self.eta, self.p))
        period = 2.0 * math.pi / math.sqrt(k / self.mass)
        if self.dynamic_overlap > 0 and self.v_impulse > 0:
            period = min(period, 4.0 * self.dynamic_overlap / self.v_impulse)
        return period

    @cached_property
    def sample_every(self) -> int:
        """Steps between probe samples: ``samples`` per ``top_period``."""
        return max(1, int(self.top_period / self.samples / self.dt))

    @cached_property
    def segment_ends(self) -> list[int]:
        """Last step of each run segment: SEGMENTS equal parts on sample boundaries
        (fewer for short runs), so the dumps of finished segments can be read
        while LAMMPS computes the next."""
        k = self.sample_every
        samples = self.steps // k
        count = max(1, min(SEGMENTS, samples // 50))
        ends = [round(samples * (i + 1) / count) * k for i in range(count - 1)]
        return [e for e in ends if 0 < e < self.steps] + [self.steps]

    @cached_property
    def snapshot_steps(self) -> np.ndarray:
        """Steps of whole-chain snapshots: when the leading peak is at log-spaced depths."""
        if self.snapshots == 0:
            return np.zeros(0, dtype=int)
        depths = np.geomspace(max(2.0, self.measured_depth / 100.0), self.measured_depth,
                              self.snapshots)
        steps = np.array([round(min(self.peak_time(h) / REFLECTION_GUARD, self.run_time) / self.dt)
                          for h in depths], dtype=int)
        return np.unique(np.clip(steps, 1, self.steps))

    def derived(self) -> dict:
        """Every derived value the run records in scene.json."""
        return {
            "static_overlap_top": float(self.static_overlaps[0]),
            "static_overlap_floor": float(self.static_overlaps[-1]),
            "dynamic_overlap_bound": self.dynamic_overlap,
            "table_overlap_range": [0.0, self.max_overlap],
            "table_length": self.table_length,
            "table_spacing_rsq": (self.deck_diameter ** 2 - (self.deck_diameter - self.max_overlap) ** 2)
                                 / (self.table_length - 1),
            "omega_max": self.omega_max,
            "stability_limit": self.stability_limit,
            "timestep": self.dt,
            "timestep_chosen": self.timestep is None,
            "steps": self.steps,
            "run_time": self.steps * self.dt,
            "measured_depth": self.measured_depth,
            "echo_time_at_depth": self.echo_time(self.measured_depth),
            "probe_grains": self.probe_grains.tolist(),
            "fit_from": self.fit_from,
            "sample_every": self.sample_every,
            "sample_interval": self.sample_every * self.dt,
            "snapshot_steps": self.snapshot_steps.tolist(),
            "segment_ends": self.segment_ends,
            "simulated_grains": self.grains,
            "deck_diameter": self.deck_diameter,
            "deck_types": self.deck_types,
            "deck_skin": self.deck_skin,
            "crosscheck_tolerance": self.check_tolerance,
            "error_budget": self.error_budget(),
        }


def chain_length(scene: Scene) -> int:
    """Fewest grains whose floor echo stays out of the measurement down to
    ``scene.depth`` (the scene's other inputs as given)."""
    depth = int(scene.depth)

    def reaches(n: int) -> bool:
        try:
            trial = scene.replace(grains=n, depth=None, duration=None)
        except InputError:
            return False
        return trial.auto_depth >= depth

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
