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
"""

from __future__ import annotations

import dataclasses
import time as _time

import numpy as np

from .scene import Scene
from .trajectory import Trajectory


def initial_displacement(scene: Scene) -> np.ndarray:
    """psi at t = 0 as the deck represents it.

    The data file's coordinates are doubles; the overlap LAMMPS sees,
    ``D0 - (z_{n+1} - z_n)``, is exact in floating point (Sterbenz), so its
    difference from the exact ``delta0`` is the deck's rounding, replayed here.
    """
    z = scene.static_positions
    delta_deck = scene.deck_diameter - np.diff(z)
    ddelta = delta_deck - scene.static_overlaps          # = psi_n - psi_{n+1}
    return np.cumsum(ddelta[::-1])[::-1]


def contact_excess(delta0: np.ndarray, eta: float, p: float):
    """A pure force function ``excess(dpsi, out)``: ``F(delta0 + dpsi) - F(delta0)``.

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
            out[:] = d
    else:
        def law(d, out):
            np.power(d, p, out=out)
    delta = np.empty_like(delta0)
    f0 = np.empty_like(delta0)
    law(np.maximum(delta0, 0.0), f0)
    f0 *= eta

    def excess(dpsi, out):
        np.add(delta0, dpsi, out=delta)
        np.maximum(delta, 0.0, out=delta)
        law(delta, out)
        out *= eta
        out -= f0
        return out
    return excess


@dataclasses.dataclass
class ReferenceResult:
    trajectory: Trajectory
    steps: int
    force_evaluations: int
    wall_s: float
    final_psi: np.ndarray
    final_velocity: np.ndarray


def chain_acceleration(delta0: np.ndarray, eta: float, p: float, mass: float, floor: bool = True):
    """A pure function ``accel(psi, out) -> out``, the right side of Eq. 6 over m.

    ``delta0`` holds the static overlap of each contact: N of them with a fixed
    floor under the last grain (``psi_{N+1} = 0``), N - 1 for a free chain.
    """
    m = len(delta0)
    excess = contact_excess(np.asarray(delta0, float), eta, p)
    dpsi = np.empty(m)
    e = np.empty(m)
    inv_m = 1.0 / mass

    def accel(psi, out):
        np.subtract(psi[:-1], psi[1:], out=dpsi[:len(psi) - 1])
        if floor:
            dpsi[-1] = psi[-1]
        excess(dpsi, e)
        out[0] = -e[0]
        np.subtract(e[:-1], e[1:], out=out[1:m])
        if not floor:
            out[-1] = e[-1]
        out *= inv_m
        return out
    return accel


def acceleration_function(scene: Scene):
    """``chain_acceleration`` for the scene's chain on its floor."""
    return chain_acceleration(scene.static_overlaps, scene.eta, scene.p, scene.mass)


def step_verlet(psi, v, a, accel, dt):
    """One velocity-Verlet step in place, as LAMMPS fix nve does it."""
    v += 0.5 * dt * a
    psi += dt * v
    accel(psi, a)
    v += 0.5 * dt * a


def run(scene: Scene, steps: int | None = None) -> ReferenceResult:
    """Integrate the scene; sample probes every ``scene.sample_every`` steps
    (step 0 included) and the whole chain at ``scene.snapshot_steps``."""
    t0 = _time.perf_counter()
    steps = scene.steps if steps is None else steps
    dt = scene.dt
    accel = acceleration_function(scene)
    psi = initial_displacement(scene)
    v = np.zeros(scene.grains)
    v[0] = scene.v_impulse
    a = accel(psi, np.empty(scene.grains))
    probes = scene.probe_grains - 1
    every = scene.sample_every
    n_samples = steps // every + 1
    vel = np.empty((n_samples, len(probes)))
    disp = np.empty((n_samples, len(probes)))
    snap_steps = [int(s) for s in scene.snapshot_steps if s <= steps]
    snaps = np.empty((len(snap_steps), scene.grains))
    psi0 = psi.copy()
    vel[0], disp[0] = v[probes], 0.0
    k, s = 1, 0
    for step in range(1, steps + 1):
        step_verlet(psi, v, a, accel, dt)
        if step % every == 0:
            vel[k] = v[probes]
            disp[k] = psi[probes] - psi0[probes]
            k += 1
        if s < len(snap_steps) and step == snap_steps[s]:
            snaps[s] = v
            s += 1
    traj = Trajectory(
        time=np.arange(n_samples) * every * dt,
        grain=scene.probe_grains.copy(),
        velocity=vel, displacement=disp,
        snapshot_time=np.array(snap_steps, dtype=float) * dt,
        snapshot_velocity=snaps,
    )
    return ReferenceResult(traj, steps, steps + 1, _time.perf_counter() - t0, psi, v)
