"""The in-house integrator's specification in NumPy: Eq. 6's force and the schemes.

With ``psi_n`` the displacement of grain n from equilibrium and
``delta_n = delta0_n + psi_n - psi_{n+1}`` the overlap of contact n
(``psi_{N+1} = 0``: the floor), Eq. 1 becomes

    m psi_n'' = e_{n-1} - e_n,   e_n = F(delta_n) - F(delta0_n),   e_0 = 0,

because the static forces balance gravity exactly (Eq. 4). These functions
are the readable specification: the compiled kernels (``kernels``) do the same
floating-point operations in the same order.
"""

from __future__ import annotations

import numpy as np

from ...model import contact
from ...model.energy import overlap_changes
from ...model.layout import Layout, layout
from ...model.plan import Plan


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


W1 = 1.0 / (2.0 - 2.0 ** (1.0 / 3.0))
W0 = 1.0 - 2.0 * W1


def step_yoshida4(psi, v, a, accel, dt, n=None):
    """One fourth-order symplectic step: Verlet substeps of w1 dt, w0 dt, w1 dt."""
    for w in (W1, W0, W1):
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
