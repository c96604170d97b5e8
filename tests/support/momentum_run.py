"""The momentum identity's run (shared by tests/unit/test_properties.py and
tests/slow/test_momentum.py): the reference stepped with the external impulses
tallied, in one chain or as rows of a batch."""

import math

import numpy as np

from granchain.engines import reference
from granchain.model.plan import Plan

from generated import U, replace

def floor_force(excess, psi: np.ndarray) -> np.ndarray:
    """G = -e_N, on chains of the shape accel sees, by the same operations."""
    dpsi = np.empty_like(psi)
    np.subtract(psi[..., :-1], psi[..., 1:], out=dpsi[..., :-1])
    dpsi[..., -1] = psi[..., -1]
    return -excess(dpsi, np.empty_like(psi))[..., -1].copy()


def momentum_run(pl: Plan, impulses, steps: int, batched: bool):
    """Integrate chains (one per impulse; ``batched``: as rows of one (B, N)
    array, else one (N,) chain) and compare sum(m v) with the impulses at every
    step. Returns, per chain, the largest |P - predicted| / bound, the momentum
    at stake (|m v_i| + sum of |impulses|), the last bound and momentum, and
    whether the top contact opened (in any chain)."""
    scene = pl.scene
    rows = [pl if v == scene.v_impulse else replace(pl, v_impulse=v) for v in impulses]
    accel = reference.acceleration_function(pl)
    excess = reference.contact_excess(pl.statics.overlaps, scene.eta, scene.p)
    m, dt, n = scene.mass, pl.dt, pl.grains
    h = 0.5 * dt
    psi = np.array([reference.initial_displacement(r) for r in rows])
    v = np.zeros_like(psi)
    v[:, 0] = impulses
    if not batched:
        (psi,), (v,) = psi, v
    a = accel(psi, np.empty_like(psi))
    g = floor_force(excess, psi)
    predicted = m * v[..., 0]                   # every other grain starts at rest
    stake = np.abs(predicted)
    slack = np.zeros_like(predicted)
    worst = np.zeros_like(predicted)
    opened = False
    for _ in range(steps):
        slack += m * np.sum(np.abs(v + h * a) + 4 * np.abs(h * a), axis=-1)
        reference.step_verlet(psi, v, a, accel, dt)
        slack += m * np.sum(np.abs(v) + 4 * np.abs(h * a), axis=-1)
        g1 = floor_force(excess, psi)
        impulse = h * (g + g1)
        predicted = predicted + impulse
        slack += 2 * h * (np.abs(g) + np.abs(g1)) + np.abs(predicted)
        stake += np.abs(impulse)
        g = g1
        momentum = m * np.sum(v, axis=-1)
        bound = U * (slack + m * (n - 1) * np.sum(np.abs(v), axis=-1) + np.abs(momentum))
        off = np.abs(momentum - predicted)
        with np.errstate(divide="ignore", invalid="ignore"):   # a chain at rest: 0 within 0
            worst = np.maximum(worst, np.where(off == 0, 0.0, off / bound))
        if n > 1:
            opened |= bool(np.any(pl.statics.overlaps[0] + psi[..., 0] - psi[..., 1] < 0))
    one = np.atleast_1d
    return dict(worst=one(worst), stake=one(stake), bound=one(bound), momentum=one(momentum),
                opened=opened)


def momentum_steps(pl: Plan, cap: int = 1200) -> int:
    """Long enough for the signal to reach the floor and come back, within the cap."""
    return int(min(cap, max(20, math.ceil(2.2 * pl.travel.travel_time(pl.grains) / pl.dt))))


def with_step(pl: Plan, fraction: float) -> Plan:
    """The plan with a step of ``fraction`` of its stability limit."""
    return replace(pl, timestep=fraction * pl.bounds.stability_limit)
