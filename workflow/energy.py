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

LAMMPS reports the same total in absolute terms: kinetic (``compute ke``),
pair (``compute pe pair``) and the external field (``fix addforce``'s scalar,
``-z F_z`` summed), which differ from the above by a constant.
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


def excess_energy(scene, psi, v) -> np.ndarray:
    """E - E_static of chains in displacement form: ``psi`` and ``v`` are (N,) or (B, N)."""
    d = overlap_changes(psi)
    contact = contact_excess_energy(scene.static_overlaps, d, scene.eta, scene.p).sum(axis=-1)
    return 0.5 * scene.mass * np.sum(np.asarray(v, float) ** 2, axis=-1) + contact


def impulse_energy(scene) -> float:
    """The energy the impulse puts in, the scale of every energy error."""
    return 0.5 * scene.mass * scene.v_impulse ** 2


def lammps_energy(lmp, fix: str = "gravity", ke: str = "ke", pe: str = "pe") -> float:
    """Total energy of a running LAMMPS instance: ``compute ke`` + ``compute pe
    pair`` + fix addforce's scalar (their ids as given; energy must have been
    tallied on this step, which a thermo output on it does)."""
    from lammps import LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR
    k = lmp.extract_compute(ke, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
    u = lmp.extract_compute(pe, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
    g = lmp.extract_fix(fix, LMP_STYLE_GLOBAL, LMP_TYPE_SCALAR)
    return float(k) + float(u) + float(g)


# LAMMPS sums absolute energies: differences below this fraction of their
# magnitude (|ke| + |pe| + |gravity's|) are rounding, not dynamics (16 ulps;
# measured: 2.4 ulps on the default 3000-grain chain)
ROUNDING = 16 * float(np.finfo(float).eps)


def read_log(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Steps, total energies and their magnitudes (``|ke| + |pe| + |gravity's|``)
    from the thermo blocks of a LAMMPS log written by a granchain deck (columns
    ``deck.ENERGY_COLUMNS``); a step printed twice (the end of one run, the
    start of the next) is kept once."""
    from .deck import ENERGY_COLUMNS
    steps, rows = [], []
    inside = False
    with open(path, errors="replace") as fh:
        for line in fh:
            words = line.split()
            if tuple(words) == ENERGY_COLUMNS:
                inside = True
                continue
            if inside:
                try:
                    step, *values = (float(w) for w in words)
                except ValueError:
                    inside = False
                    continue
                if len(values) != len(ENERGY_COLUMNS) - 1:
                    inside = False
                    continue
                if not steps or int(step) != steps[-1]:
                    steps.append(int(step))
                    rows.append(values)
    values = np.array(rows).reshape(len(rows), len(ENERGY_COLUMNS) - 1)
    return np.array(steps, dtype=np.int64), values.sum(axis=1), np.abs(values).sum(axis=1)
