"""Closed forms the tests hold the engines to: the linear chain's Bessel
solution and Verlet's phase error on it, and Hertz's head-on collision."""

import math

import numpy as np
from scipy.special import gamma, jv

from granchain.model.plan import Plan
from granchain.model.scene import Scene


def rel_diff(v, target):
    """Per probe: max_t |v - target| / max_t |target|."""
    return np.abs(v - target).max(axis=0) / np.abs(target).max(axis=0)


def verlet_frequency(omega, dt):
    """Frequency of velocity Verlet's discrete harmonic oscillator,
    sin(omega~ dt / 2) = omega dt / 2: omega (1 + (omega dt)**2 / 24 + ...)."""
    return 2.0 / dt * np.arcsin(0.5 * omega * dt)


def linear_closed_form(scene: Scene, time, grains):
    """Velocity of grain n of the semi-infinite linear chain with a free top:
    v_n(t) = v_i [J_{2(n-1)}(2 w t) + J_{2n}(2 w t)], w = sqrt(k/m), k = eta.

    The infinite chain's response to a velocity impulse at site 0 is
    v_j = v_i J_{2j}(2 w t); a free end between grains 0 and 1 is the mirror
    image of the impulse at grain 1 placed at grain 0 (contact 0 never
    stretches). With p = 1 the displacement dynamics is exactly linear and
    does not depend on g (static forces balance gravity) while no contact
    opens (the dynamic overlap stays below the top's static one, m g / eta).
    """
    w = math.sqrt(scene.eta / scene.mass)
    n = np.asarray(grains, float)[None, :]
    x = 2.0 * w * np.asarray(time, float)[:, None]
    return scene.v_impulse * (jv(2.0 * (n - 1.0), x) + jv(2.0 * n, x))


def verlet_phase_bound(pl: Plan) -> float:
    """Relative velocity error of Verlet on the linear chain by the run's end T.

    Each mode's frequency is off by omega (omega dt)**2 / 24; the error grows
    linearly in time. Measured max_t |v - closed form| / max |closed form| over
    the probes of the 200-grain chain: (w dt)**2 w T / 23.2 at dt, dt/2 and dt/4
    (pure dt**2: ratios 4.006 and 3.994). Allowed: twice that, /12.
    """
    w = math.sqrt(pl.scene.eta / pl.scene.mass)
    return (w * pl.dt) ** 2 * w * pl.schedule.run_time / 12.0


LINEAR = dict(p=1.0, grains=200, v_impulse=1e-3)


I_HERTZ = gamma(1.4) * gamma(0.5) / gamma(0.9)


def hertz(m1, r1, mat1, m2, r2, mat2, v):
    """delta_max and contact time of a head-on collision (r2, m2 None: a flat, infinitely heavy)."""
    m_red = m1 if m2 is None else m1 * m2 / (m1 + m2)
    r_red = r1 if r2 is None else r1 * r2 / (r1 + r2)
    e_star = 1.0 / (mat1.compliance + (0.0 if mat2 is None else mat2.compliance))
    delta = (15.0 * m_red * v * v / (16.0 * e_star * math.sqrt(r_red))) ** 0.4
    return delta, 2.0 * delta / v * I_HERTZ
