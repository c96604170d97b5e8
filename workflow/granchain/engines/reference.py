"""The in-house integrator: Eq. 1 in displacement-from-equilibrium form (Eq. 6).

With ``psi_n`` the displacement of grain n from equilibrium and
``delta_n = delta0_n + psi_n - psi_{n+1}`` the overlap of contact n
(``psi_{N+1} = 0``: the floor), Eq. 1 becomes

    m psi_n'' = e_{n-1} - e_n,   e_n = F(delta_n) - F(delta0_n),   e_0 = 0,

because the static forces balance gravity exactly (Eq. 4). Working with psi
keeps the weak signal (~1e-5 of a grain) at full precision, where absolute
coordinates of ~1e5 would round it. The scheme is velocity Verlet, step for
step what LAMMPS' ``fix nve`` does, so a difference between the two is the
contact table and LAMMPS' rounding, never the method.

The start is the deck's own: grains sit where the data file puts them (the
equilibrium rounded to doubles), and grain 1 moves down at ``v_impulse``.

Other schemes, for the work-precision benchmark (``SCHEMES``): ``yoshida4``,
the fourth-order symplectic triple jump (three Verlet substeps, weights
``w1, w0, w1``); ``gear3``, the paper's third-order Gear predictor-corrector
(four Nordsieck values x, v dt, a dt^2/2, b dt^3/6; corrector 1/6, 5/6, 1, 1/3).

Savings: ``window`` (``model.window``) integrates only the grains the
signal can have reached (the rest sit at the deck's equilibrium); ``run_batch``
integrates many scenes of one chain as rows of one array; and the steps between
two observations run in one call of a compiled kernel (``kernels``, the same
arithmetic as the NumPy code here, which stays the readable specification).
"""

from __future__ import annotations

import dataclasses
import time as _time

import numpy as np

from . import deck, kernels
from .deck import Layout, layout
from .guard import EVERY as GUARD_EVERY, Guard
from .trajectory import Trajectory, contact_forces
from ..model import contact, window as windows
from ..model.energy import overlap_changes
from ..model.plan import Plan


def initial_displacement(plan: Plan, lay: Layout | None = None) -> np.ndarray:
    """psi at t = 0 as the deck represents it.

    The data file's coordinates are doubles; the overlap LAMMPS sees,
    ``D0 - (z_{n+1} - z_n)``, is exact in floating point (Sterbenz), so its
    difference from the exact ``delta0`` is the deck's rounding, replayed here.
    """
    lay = layout(plan) if lay is None else lay
    delta_deck = lay.diameter - np.diff(lay.positions)
    ddelta = delta_deck - plan.statics.overlaps          # = psi_n - psi_{n+1}
    return np.cumsum(ddelta[::-1])[::-1]


def _first(values, n):
    """The first n entries of a per-contact or per-grain array; a number as it is."""
    return values[:n] if isinstance(values, np.ndarray) else values


def contact_excess(delta0: np.ndarray, eta, p: float):
    """A pure force function ``excess(dpsi, out)``: ``F(delta0 + dpsi) - F(delta0)``,
    over the last axis (``dpsi`` may hold one chain per row). ``eta``: one
    number, or one per contact (a chain of different beads).

    ``F(delta0)`` is evaluated by the same arithmetic, so the excess is exactly
    zero at equilibrium: the static chain is balanced to the last bit.
    """
    if p == 1.5:
        def law(d, out):
            np.sqrt(d, out=out)
            out *= d
    elif p == 2.0:
        def law(d, out):
            np.multiply(d, d, out=out)
    elif p == 1.0:
        def law(d, out):
            out[...] = d
    else:
        def law(d, out):
            np.power(d, p, out=out)
    delta0 = np.asarray(delta0, float)
    f0 = np.empty_like(delta0)
    law(np.maximum(delta0, 0.0), f0)
    f0 *= eta
    buffers = {}

    def excess(dpsi, out):
        n = dpsi.shape[-1]
        delta = buffers.get(dpsi.shape)
        if delta is None:
            delta = buffers[dpsi.shape] = np.empty(dpsi.shape)
        np.add(delta0[:n], dpsi, out=delta)
        np.maximum(delta, 0.0, out=delta)
        law(delta, out)
        out *= _first(eta, n)
        out -= f0[:n]
        return out
    excess.equilibrium = f0          # F(delta0), per contact
    return excess


@dataclasses.dataclass
class ReferenceResult:
    trajectory: Trajectory
    steps: int
    force_evaluations: int
    wall_s: float
    final_psi: np.ndarray
    final_velocity: np.ndarray
    atom_steps: int = 0        # grains integrated, summed over steps
    energy_error: float | None = None   # largest |E - E0| / (m v_i**2 / 2) the guard saw


def chain_acceleration(delta0: np.ndarray, eta, p: float, mass, floor: bool = True):
    """A pure function ``accel(psi, out, n=None) -> out``, the right side of Eq. 6 over m.

    ``delta0`` holds the static overlap of each contact: N of them with a fixed
    floor under the last grain (``psi_{N+1} = 0``), N - 1 for a free chain.
    ``eta`` (per contact) and ``mass`` (per grain) are numbers or arrays.
    ``psi`` is (N,) or (B, N), one chain per row. With ``n`` only grains
    ``1..n`` are computed, grain n + 1 held where it is (``out[..., n:]`` is
    left as it was).
    """
    excess = contact_excess(np.asarray(delta0, float), eta, p)
    inv_m = 1.0 / mass
    buffers = {}

    def accel(psi, out, n=None):
        full = psi.shape[-1]
        n = full if n is None or n >= full else n
        key = psi.shape[:-1] + (n,)
        if key not in buffers:
            buffers[key] = (np.empty(key), np.empty(key))
        dpsi, e = buffers[key]
        if n < full:
            np.subtract(psi[..., :n], psi[..., 1:n + 1], out=dpsi)
        else:
            np.subtract(psi[..., :-1], psi[..., 1:], out=dpsi[..., :full - 1])
            if floor:
                dpsi[..., -1] = psi[..., -1]
        contacts = n if (n < full or floor) else full - 1
        excess(dpsi[..., :contacts], e[..., :contacts])
        o = out[..., :n]
        o[..., 0] = -e[..., 0]
        np.subtract(e[..., :n - 1], e[..., 1:n], out=o[..., 1:n])
        if n == full and not floor:
            o[..., -1] = e[..., full - 2]
        o *= _first(inv_m, n)
        return out
    return accel


def acceleration_function(plan: Plan):
    """``chain_acceleration`` for the plan's chain on its floor."""
    st = plan.statics
    return chain_acceleration(st.overlaps, st.eta, plan.scene.p, st.mass)


def step_verlet(psi, v, a, accel, dt, n=None):
    """One velocity-Verlet step in place, as LAMMPS fix nve does it (on grains
    ``:n`` only, when given)."""
    sl = np.s_[..., :n]
    v[sl] += 0.5 * dt * a[sl]
    psi[sl] += dt * v[sl]
    accel(psi, a, n)
    v[sl] += 0.5 * dt * a[sl]


_W1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
_W0 = 1.0 - 2.0 * _W1


def step_yoshida4(psi, v, a, accel, dt, n=None):
    """One fourth-order symplectic step: Verlet substeps of w1 dt, w0 dt, w1 dt."""
    for w in (_W1, _W0, _W1):
        step_verlet(psi, v, a, accel, w * dt, n)


class Gear3:
    """The paper's third-order Gear predictor-corrector, in Nordsieck form.

    State (x, v dt, a dt^2/2, b dt^3/6) with b = da/dt; one force evaluation
    per step. ``psi`` and ``v`` are kept in step with the state.
    """

    CORRECTOR = (1.0 / 6.0, 5.0 / 6.0, 1.0, 1.0 / 3.0)

    def __init__(self, v, a, jerk, dt):
        self.r1 = v * dt
        self.r2 = a * (0.5 * dt * dt)
        self.r3 = jerk * (dt ** 3 / 6.0)

    def step(self, psi, v, a, accel, dt, n=None):
        sl = np.s_[..., :n]
        r1, r2, r3 = self.r1[sl], self.r2[sl], self.r3[sl]
        psi[sl] += r1 + r2 + r3
        r1 += 2.0 * r2 + 3.0 * r3
        r2 += 3.0 * r3
        accel(psi, a, n)
        corr = a[sl] * (0.5 * dt * dt) - r2
        c0, c1, c2, c3 = self.CORRECTOR
        psi[sl] += c0 * corr
        r1 += c1 * corr
        r2 += c2 * corr
        r3 += c3 * corr
        v[sl] = r1 / dt


SCHEMES = {"verlet": 1, "yoshida4": 3, "gear3": 1}   # force evaluations per step
def initial_jerk(plan: Plan, psi, v) -> np.ndarray:
    """da/dt at t = 0: each contact's stiffness times its rate of compression."""
    st = plan.statics
    k = contact.stiffness(st.overlaps + overlap_changes(psi), st.eta, plan.scene.p)
    rate = k * overlap_changes(v)
    jerk = np.empty_like(psi)
    jerk[..., 0] = -rate[..., 0]
    jerk[..., 1:] = rate[..., :-1] - rate[..., 1:]
    return jerk / st.mass


def initial_state(plans) -> tuple[np.ndarray, np.ndarray]:
    """psi and v at t = 0, one row per plan: the deck's equilibrium, grain 1 at
    its impulse."""
    psi = np.array([initial_displacement(pl) for pl in plans])
    v = np.zeros_like(psi)
    v[:, 0] = [pl.statics.velocity for pl in plans]
    return psi, v


KERNELS = ("compiled", "numpy")   # who steps: the numba kernels, or the NumPy specification


def default_kernel() -> str:
    return "compiled" if kernels.available else "numpy"


class State:
    """A run in progress: psi, v, a (rows of one array, (B, N)) and the scheme
    that advances them, by the NumPy code above or by its compiled twin."""

    def __init__(self, plans, scheme: str, dt: float, kernel: str | None = None):
        if scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {', '.join(SCHEMES)}")
        kernel = default_kernel() if kernel is None else kernel
        if kernel not in KERNELS or (kernel == "compiled" and not kernels.available):
            raise ValueError(f"kernel must be one of {', '.join(KERNELS)} (compiled needs numba)")
        first = plans[0]
        self.scheme, self.dt, self.kernel = scheme, dt, kernel
        self.accel = acceleration_function(first)
        self.psi, self.v = initial_state(plans)
        self.a = self.accel(self.psi, np.empty_like(self.psi))
        self.gear = (Gear3(self.v, self.a, initial_jerk(first, self.psi, self.v), dt)
                     if scheme == "gear3" else None)
        if kernel == "compiled":
            kernels.warm_up()
            st, grains = first.statics, self.psi.shape[-1]

            def per(values, size):   # a fresh writable array: one compiled signature
                return np.array(np.broadcast_to(np.asarray(values, float), (size,)))
            delta0 = np.array(st.overlaps, float)
            eta = per(st.eta, len(delta0))
            f0 = contact_excess(delta0, st.eta, first.scene.p).equilibrium
            with np.errstate(divide="ignore"):
                inv_d0 = np.where(delta0 > 0.0, 1.0 / delta0, np.inf)   # an open contact: pow
            self.model = (delta0, eta, f0, inv_d0, per(1.0 / st.mass, grains),
                          float(first.scene.p), kernels.law_code(first.scene.p))
            self.scratch = np.empty_like(self.psi)
            self.corrector = np.array(Gear3.CORRECTOR)
            self.dts = np.array([w * dt for w in (_W1, _W0, _W1)] if scheme == "yoshida4" else [dt])

    @property
    def grains(self) -> int:
        return self.psi.shape[-1]

    def advance(self, steps: int, n: int | None = None) -> None:
        """``steps`` steps on grains ``:n`` (all without ``n``), in place."""
        if steps <= 0:
            return
        if self.kernel == "compiled":
            n = self.grains if n is None else min(n, self.grains)
            if self.gear is None:
                kernels.verlet(self.psi, self.v, self.a, self.scratch, *self.model, self.dts,
                               steps, n, True)
            else:
                g = self.gear
                kernels.gear3(self.psi, self.v, self.a, self.scratch, g.r1, g.r2, g.r3,
                              self.corrector, *self.model, self.dt, steps, n, True)
            return
        stepper = (self.gear.step if self.gear is not None
                   else step_verlet if self.scheme == "verlet" else step_yoshida4)
        n = None if n is None or n >= self.grains else n
        for _ in range(steps):
            stepper(self.psi, self.v, self.a, self.accel, self.dt, n)


def start(plans, scheme: str, dt: float, kernel: str | None = None) -> State:
    """Everything a run of ``plans`` (one chain) with ``scheme`` at ``dt`` starts
    from: psi, v, a at t = 0 and the stepper (``kernel``: ``KERNELS``)."""
    return State(plans, scheme, dt, kernel)


def integrate(state: State, steps: int, observe, stops=None, blocks=None) -> int:
    """Advance ``state`` by ``steps`` steps, calling ``observe(step, psi, v)``
    after each step in ``stops`` (step numbers; every step without them);
    ``blocks`` (``model.window.blocks``: last step and grains of each block)
    limits each block to the grains the signal can have reached. Between two
    calls the steps run in one go. Returns the atom-steps integrated. The one
    stepping loop of the engine."""
    grains = state.grains
    if blocks is None:
        blocks = [(steps, grains)]
    ends = np.array([e for e, _ in blocks], dtype=np.int64)
    size = np.array([min(grains, n) for _, n in blocks], dtype=np.int64)
    if ends[-1] < steps:
        raise ValueError(f"the window's blocks end at step {ends[-1]}, before step {steps}")
    every = None if stops is None else set(int(x) for x in stops)
    marks = np.arange(1, steps + 1) if stops is None else np.array(sorted(
        {x for x in every if 0 < x <= steps} | {steps}), dtype=np.int64)
    marks = np.union1d(marks, ends[ends < steps])
    atom_steps, step = 0, 0
    with np.errstate(over="ignore", invalid="ignore"):   # a blow-up is the guard's to report
        for mark in marks.tolist():
            n = int(size[np.searchsorted(ends, mark)])
            state.advance(mark - step, n)
            atom_steps += (mark - step) * n
            step = mark
            if every is None or step in every:
                observe(step, state.psi, state.v)
    return atom_steps


def _check_batch(plans):
    def chain(pl):
        s, st = pl.scene, pl.statics
        return {"p": s.p, "eta": st.etas, "mass": st.masses, "gravity": st.gravity,
                "grains": pl.grains, "dt": pl.dt, "compact_deck": s.compact_deck,
                "static overlaps": st.overlaps}
    first = chain(plans[0])
    for pl in plans[1:]:
        for k, value in chain(pl).items():
            if not np.array_equal(value, first[k]):
                raise ValueError(f"scenes of a batch must agree on {k}")


def run(plan: Plan, steps: int | None = None, scheme: str = "verlet",
        window: bool | list = False, guard: bool = True, kernel: str | None = None) -> ReferenceResult:
    """Integrate the plan; sample probes every ``budget.sample_every`` steps
    (step 0 included) and the whole chain at ``schedule.snapshot_steps``. With
    ``guard`` the run stops with StabilityError as soon as it blows up (see
    ``guard``; checked every ``guard.EVERY`` steps and at the end)."""
    return run_batch([plan], None if steps is None else [steps], scheme, window, guard, kernel)[0]


class _Recorder:
    """One scene's samples, taken from its row of the batch on its own schedule."""

    def __init__(self, plan: Plan, steps: int, psi0: np.ndarray, v0: np.ndarray):
        self.plan, self.steps = plan, steps
        self.probes = plan.statics.index(plan.schedule.probe_grains)
        self.sensors = deck.sensor_atoms(plan) - 1
        self.every = plan.budget.sample_every
        n = steps // self.every + 1
        self.vel, self.disp = np.empty((n, len(self.probes))), np.empty((n, len(self.probes)))
        self.moved = np.empty((n, len(self.sensors)))
        self.sensor0 = psi0[self.sensors].copy()
        self.moved[0] = 0.0
        self.snap_steps = [int(x) for x in plan.schedule.snapshot_steps if x <= steps]
        self.snaps = np.empty((len(self.snap_steps), plan.grains))
        self.psi0 = psi0[self.probes].copy()
        self.vel[0], self.disp[0] = v0[self.probes], 0.0
        self.k, self.s = 1, 0
        self.final = None

    def take(self, step: int, psi, v):
        if step % self.every == 0:
            self.vel[self.k] = v[self.probes]
            self.disp[self.k] = psi[self.probes] - self.psi0
            self.moved[self.k] = psi[self.sensors] - self.sensor0
            self.k += 1
        if self.s < len(self.snap_steps) and step == self.snap_steps[self.s]:
            self.snaps[self.s] = v
            self.s += 1
        if step == self.steps:
            self.final = (psi.copy(), v.copy())

    def trajectory(self) -> Trajectory:
        dt = self.plan.dt
        start = layout(self.plan).start_overlaps
        return Trajectory(time=np.arange(len(self.vel)) * self.every * dt,
                          grain=self.plan.schedule.probe_grains.copy(), velocity=self.vel,
                          displacement=self.disp,
                          snapshot_time=np.array(self.snap_steps, dtype=float) * dt,
                          snapshot_velocity=self.snaps,
                          force=contact_forces(self.plan, start, self.sensors, self.moved))


def run_batch(plans, steps=None, scheme: str = "verlet", window: bool | list = False,
              guard: bool = True, kernel: str | None = None) -> list[ReferenceResult]:
    """Integrate plans that share the chain and the step (they may differ in
    impulse, probes, sampling and length of run) as rows of one array; each
    result is the one ``run`` gives. ``steps``: one count per plan."""
    t0 = _time.perf_counter()
    first = plans[0]
    _check_batch(plans)
    counts = [pl.steps for pl in plans] if steps is None else [int(x) for x in steps]
    total = max(counts)
    dt = first.dt
    state = start(plans, scheme, dt, kernel)
    psi, v = state.psi, state.v
    if window is True:       # the fastest scene's bound serves the whole batch
        fastest = max(plans, key=lambda pl: pl.statics.velocity)
        window = windows.blocks(fastest, windows.REFERENCE_EVERY, total)
    recorders = [_Recorder(pl, c, psi[j], v[j]) for j, (pl, c) in enumerate(zip(plans, counts))]
    guards = [Guard(pl, psi[j], v[j]) for j, pl in enumerate(plans)] if guard else []
    stops = set()
    for rec in recorders:
        stops.update(range(rec.every, rec.steps + 1, rec.every))
        stops.update(rec.snap_steps)
        stops.add(rec.steps)
        if guards:
            stops.update(range(GUARD_EVERY, rec.steps + 1, GUARD_EVERY))

    ends = np.array([e for e, _ in window], dtype=np.int64) if window else None

    def observe(step, psi, v):
        n = None if ends is None else window[int(np.searchsorted(ends, step))][1]
        for j, rec in enumerate(recorders):
            if step <= rec.steps:
                rec.take(step, psi[j], v[j])
                if guards and (step % GUARD_EVERY == 0 or step == rec.steps):
                    guards[j].enforce(step, psi[j], v[j], n)   # grains from n on never moved

    atom_steps = integrate(state, total, observe, stops, window or None)
    wall = (_time.perf_counter() - t0) / len(plans)
    evaluations = SCHEMES[scheme]
    return [ReferenceResult(rec.trajectory(), rec.steps, evaluations * rec.steps + 1, wall,
                            *(rec.final or (psi[j].copy(), v[j].copy())), atom_steps,
                            guards[j].worst if guards else None)
            for j, rec in enumerate(recorders)]
