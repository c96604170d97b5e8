"""Total energy of the chain: kinetic + contact + gravitational.

Relative to the static chain (Eq. 4) the total energy is

    E - E_static = sum_n m v_n**2 / 2 + sum_n B_n,
    B_n = V(delta0_n + d_n) - V(delta0_n) - F(delta0_n) d_n,   d_n = psi_n - psi_{n+1},

because the gravitational energy ``-m g sum psi_n`` is exactly the linear
term: ``sum_n F(delta0_n) d_n = m g sum_n psi_n`` (the static forces balance
the weight above each contact). B_n >= 0 is the contact's Bregman divergence,
evaluated here without the cancellation of ``V(delta0 + d) - V(delta0)``
(a series in ``d / delta0`` where that ratio is small), so the excess energy of
a weak signal keeps its digits. ``E - E_static`` is the impulse's energy
``m v_i**2 / 2`` for the exact dynamics at every instant.

LAMMPS reports the same total in absolute terms (``engines.lammps.log``), which
differs from the above by a constant.
"""

from __future__ import annotations

import numpy as np

SERIES_BELOW = 1e-3     # |d / delta0| below this: B from its Taylor series (error ~x**5)


def contact_excess_energy(delta0, d, eta: float, p: float) -> np.ndarray:
    """B(d) = V(delta0 + d) - V(delta0) - F(delta0) d for each contact (>= 0)."""
    delta0 = np.asarray(delta0, float)
    d = np.asarray(d, float)
    q = p + 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(delta0 > 0, d / delta0, np.inf)
        v0 = eta / q * delta0 ** q
        # (1 + x)**q - 1 - q x, in two forms
        series = x * x * (q * p / 2.0) * (1.0 + x * ((p - 1.0) / 3.0) * (1.0 + x * (p - 2.0) / 4.0))
        direct = np.expm1(q * np.log1p(np.maximum(x, -1.0))) - q * x
        small = np.abs(x) < SERIES_BELOW
        closed = v0 * np.where(small, series, direct)
    opened = delta0 + d <= 0.0                       # the contact carries nothing: V = 0
    unloaded = ~(delta0 > 0)                          # no static load: B = V(d)
    out = np.where(unloaded, eta / q * np.maximum(d, 0.0) ** q, closed)
    out = np.where(opened & ~unloaded, -v0 - eta * delta0 ** p * d, out)
    return out


def overlap_changes(psi) -> np.ndarray:
    """d_n = psi_n - psi_{n+1} of every contact, the floor's (psi_{N+1} = 0) last."""
    psi = np.asarray(psi, float)
    return np.concatenate([psi[..., :-1] - psi[..., 1:], psi[..., -1:]], axis=-1)


def excess_energy(plan, psi, v) -> np.ndarray:
    """E - E_static of chains in displacement form: ``psi`` and ``v`` are (N,) or (B, N)."""
    st = plan.statics
    d = overlap_changes(psi)
    contact = contact_excess_energy(st.overlaps, d, st.eta, plan.scene.p).sum(axis=-1)
    v = np.asarray(v, float)
    if isinstance(st.mass, np.ndarray):
        kinetic = 0.5 * np.sum(st.mass * v ** 2, axis=-1)
    else:
        kinetic = 0.5 * st.mass * np.sum(v ** 2, axis=-1)
    return kinetic + contact


def energy_parts(plan, psi, v, contacts: int | None = None) -> np.ndarray:
    """Grain n's kinetic energy plus contact n's excess energy (the one below
    it), for each grain of one chain: their sum is ``excess_energy``. With
    ``contacts``, ``psi`` and ``v`` are the chain's first grains and only that
    many contacts (each with the grain below it) are computed."""
    st = plan.statics
    psi, v = np.asarray(psi, float), np.asarray(v, float)
    k = len(psi) if contacts is None else int(contacts)
    d = overlap_changes(psi)[:k] if contacts is None else psi[:k] - psi[1:k + 1]
    eta = st.eta[:k] if isinstance(st.eta, np.ndarray) else st.eta
    out = contact_excess_energy(st.overlaps[:k], d, eta, plan.scene.p)
    mass = st.mass[:k] if isinstance(st.mass, np.ndarray) else st.mass
    return out + 0.5 * mass * v[:k] ** 2


SPLIT_COLUMNS = ("time", "kinetic", "contact", "gravitational", "dissipated", "total")


def split(plan, psi, v, time: float, dissipated: float) -> dict:
    """The chain's energy above the static chain at ``time``, by part: kinetic,
    contact (``V(delta) - V(delta0)``), gravitational (the weights' and the
    precompression's, ``- sum F(delta0) d``: with the contact part it is the sum
    of the Bregman terms) and ``dissipated`` (the damping's work so far);
    ``total`` is their sum, the impulse's energy for the exact dynamics."""
    st = plan.statics
    psi, v = np.asarray(psi, float), np.asarray(v, float)
    d = overlap_changes(psi)
    bregman = float(contact_excess_energy(st.overlaps, d, st.eta, plan.scene.p).sum())
    linear = float(np.sum(np.asarray(st.eta) * np.maximum(st.overlaps, 0.0) ** plan.scene.p * d))
    kinetic = float(0.5 * np.sum(np.asarray(st.mass) * v ** 2))
    return {"time": float(time), "kinetic": kinetic, "contact": bregman + linear,
            "gravitational": -linear, "dissipated": float(dissipated),
            "total": kinetic + bregman + float(dissipated)}


def impulse_energy(plan) -> float:
    """The energy the impulse (or the striker) puts in above the static chain, the
    scale of every energy error (``plan.bounds.impulse_energy``)."""
    return plan.bounds.impulse_energy
