"""The power-law contact between neighbouring grains.

For an overlap ``delta = D0 - r > 0`` the repulsive force is
``F = eta * delta**p`` and the pair energy ``V = eta / (p + 1) * delta**(p + 1)``,
so ``F = -dV/dr``. Separated grains (``delta <= 0``) feel nothing: the chain
carries no tension.
"""

import itertools
import math

import numpy as np


def portable_power(x, y: float) -> np.ndarray:
    """``x**y`` element by element through the C library's ``pow``. NumPy's
    vectorised power picks a routine by CPU: with AVX-512 it returns a last bit
    that differs, for a few per cent of arguments, from the one without. What
    the deck writes as text (the static overlaps behind the coordinates, the
    contact table) must be the same on every machine, so it is computed here."""
    x = np.asarray(x, dtype=float)
    values = x.ravel().tolist()
    try:
        powers = list(map(math.pow, values, itertools.repeat(y, len(values))))
    except OverflowError:       # NumPy's inf where it overflows, which the callers test for
        powers = [_pow(v, y) for v in values]
    return np.array(powers, dtype=float).reshape(x.shape)


def _pow(x: float, y: float) -> float:
    try:
        return math.pow(x, y)
    except OverflowError:
        return math.inf


def force(delta, eta: float, p: float):
    """Contact force ``eta * delta**p`` (zero where ``delta <= 0``), with
    ``portable_power``."""
    return eta * portable_power(np.maximum(delta, 0.0), p)


def energy(delta, eta: float, p: float):
    """Contact energy ``eta / (p + 1) * delta**(p + 1)`` (zero where ``delta <= 0``),
    with ``portable_power``."""
    return eta / (p + 1.0) * portable_power(np.maximum(delta, 0.0), p + 1.0)


def stiffness(delta, eta: float, p: float):
    """Contact stiffness ``dF/d delta = p * eta * delta**(p - 1)``."""
    delta = np.asarray(delta, dtype=float)
    return p * eta * np.power(np.maximum(delta, 0.0), p - 1.0)


def max_dynamic_overlap(energy_budget: float, eta: float, p: float) -> float:
    """Upper bound on the extra compression one contact can take (p >= 1).

    The excess energy over the static state, ``m v_i**2 / 2``, is conserved and
    every contact's share of it is its Bregman divergence
    ``B(d) = V(d0 + d) - V(d0) - F(d0) d >= 0``. For ``p >= 1`` the force is
    superadditive, ``F(d0 + x) - F(d0) >= F(x)``, so ``B(d) >= eta d**(p+1)/(p+1)``
    and ``d <= ((p + 1) E / eta)**(1/(p + 1))`` whatever the static overlap.
    """
    if energy_budget <= 0.0:
        return 0.0
    return ((p + 1.0) * energy_budget / eta) ** (1.0 / (p + 1.0))
