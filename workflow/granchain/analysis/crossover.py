"""Where the strongly nonlinear signal turns into the gravity-dominated one.

The local exponent ``alpha(h) = d ln v_peak / d ln h`` is ~0 while the impulse's
solitary wave dominates and tends to the weak value of Eq. 22 once gravity
does. The crossover depth ``h_c`` is where ``alpha`` reaches half the weak
value. Argument for its scaling: gravity matters once the weight above,
``m g h``, is comparable to the solitary wave's force ``eta delta_s**p``, with
``eta delta_s**(p+1) ~ m v**2`` (its energy), so

    h_c ~ (eta / (m g)) * (m v**2 / eta)**(p / (p + 1))   i.e.  h_c ~ v**(2p/(p+1)).
"""

from __future__ import annotations

import numpy as np

from . import series


def local_exponent(h, y) -> tuple[np.ndarray, np.ndarray]:
    """(depth, d ln y / d ln h) from neighbouring points, at their geometric mean depth."""
    h, y = np.asarray(h, float), np.asarray(y, float)
    ok = np.isfinite(h) & np.isfinite(y) & (h > 0) & (y > 0)
    h, y = h[ok], y[ok]
    if len(h) < 2:
        return np.zeros(0), np.zeros(0)
    lh, ly = np.log(h), np.log(y)
    return np.exp(0.5 * (lh[1:] + lh[:-1])), np.diff(ly) / np.diff(lh)


def crossover_depth(depth, alpha, alpha_weak: float, fraction: float = 0.5) -> float:
    """Shallowest depth where the local exponent first reaches ``fraction`` of
    the weak value (interpolated in ln h); NaN if it never does, or starts there."""
    depth, alpha = np.asarray(depth, float), np.asarray(alpha, float)
    target = fraction * alpha_weak
    reached = alpha / alpha_weak >= fraction
    if len(alpha) == 0 or not reached.any() or reached[0]:
        return float("nan")
    k = int(np.argmax(reached))
    return series.crossing(depth, alpha, k, target)


def predicted_depth(v_impulse, p, eta, mass, gravity) -> float:
    """``(eta / (m g)) (m v**2 / eta)**(p/(p+1))``: the scaling argument's h_c,
    up to an order-one factor."""
    return eta / (mass * gravity) * (mass * v_impulse ** 2 / eta) ** (p / (p + 1.0))
