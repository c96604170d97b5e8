"""What theory says: the weak-impulse exponents (Sec. III) and wave speeds.

Exponents are of power laws in depth ``h`` (grain index from the top):
``A ~ h**displacement``, ``v ~ h**velocity`` and so on. Speeds are in grains
per unit time, in the scene's own units.
"""

import math


def weak_exponents(p: float) -> dict:
    """Weakly nonlinear exponents for contact exponent ``p``.

    displacement: -(1 - 1/p)/4 (Eq. 18); velocity: -(1/3 + 1/p)/4 (Eq. 22);
    rise_time: -1/6 + 1/(2p) (Eq. 24, the period); width: 1/3 (Eq. 25);
    speed: (1 - 1/p)/2 (Eq. 11, the phase speed).
    """
    return {
        "velocity": -(1.0 / 3.0 + 1.0 / p) / 4.0,
        "displacement": -(1.0 - 1.0 / p) / 4.0,
        "speed": (1.0 - 1.0 / p) / 2.0,
        "rise_time": -1.0 / 6.0 + 1.0 / (2.0 * p),
        "width": 1.0 / 3.0,
    }


def solitary_speed(v_grain, p, eta, mass) -> float:
    """Long-wave estimate of the solitary-wave speed of an unloaded chain.

    Nesterenko's continuum limit for ``F = eta * delta**p`` gives
    ``V = (2/(p+1))**(1/(p+1)) * (eta/m)**(1/(p+1)) * v**((p-1)/(p+1))`` grains
    per unit time for grain velocity ``v``: the strongly nonlinear counterpart
    of the linear sound speed, and a planning estimate only.
    """
    if v_grain <= 0.0:
        return 0.0
    q = 1.0 / (p + 1.0)
    return (2.0 * q) ** q * (eta / mass) ** q * v_grain ** ((p - 1.0) * q)


def sound_speed(p, eta, mass, overlap) -> float:
    """Long-wave sound speed of a chain statically compressed to ``overlap``,
    ``sqrt(k/m)`` grains per unit time with ``k = p eta overlap**(p-1)`` the
    contact's stiffness there; 0 for an unloaded chain (p > 1), which has none."""
    if overlap <= 0.0:
        return 0.0
    return math.sqrt(p * eta * overlap ** (p - 1.0) / mass)


def _nesterenko_shape(x: float) -> float:
    """``V / c_s`` of the Hertz solitary wave whose largest overlap is ``x``
    times the static one (Nesterenko, Dynamics of Heterogeneous Materials,
    Springer 2001, Sec. 1.3): 1 as x -> 1, ``sqrt(8/15) x**(1/4)`` for x >> 1."""
    if x - 1.0 < 1e-3:        # the closed form loses digits to its 0/0 here: its series
        e = x - 1.0
        return 1.0 + e / 12.0 - e * e / 72.0
    return math.sqrt(4.0 / 15.0 * (3.0 + 2.0 * x ** 2.5 - 5.0 * x)) / (x - 1.0)


def long_wave_speed(v_grain, p, eta, mass, overlap=0.0) -> float | None:
    """Nesterenko's long-wave solitary-wave speed, in grains per unit time, for
    the wave whose grains reach velocity ``v_grain`` (a length per time) in a
    chain statically compressed to ``overlap``: ``solitary_speed`` unloaded;
    for a precompressed Hertz chain (p = 3/2) the speed of his Eq. (1.3.50),
    which falls to ``sound_speed`` as v -> 0, solved with the wave's own
    relation of overlap to velocity, ``delta_m = overlap + v / V``. None for a
    precompressed chain of another p (no closed form here)."""
    if overlap <= 0.0:
        return solitary_speed(v_grain, p, eta, mass)
    if p != 1.5:
        return None
    c = sound_speed(p, eta, mass, overlap)
    if v_grain <= 0.0:
        return c
    from scipy.optimize import brentq

    def gap(speed):          # increasing in speed: the wave's own overlap falls as it speeds up
        return speed - c * _nesterenko_shape(1.0 + v_grain / (speed * overlap))
    hi = 2.0 * (c + solitary_speed(v_grain, p, eta, mass))
    return float(brentq(gap, c, hi, xtol=1e-14 * hi, rtol=1e-13))


# -- the leading front (docs/asymptotics.md) -------------------------------------
#
# Linearised about the static chain, contact n is a spring of stiffness k_n and the
# local dispersion is omega = 2 c_n sin(q/2), c_n = sqrt(k_n/m) in grains per unit
# time. The group velocity is largest at q -> 0, where omega'' = 0 and
# omega''' = -c/4: there the saddle-point form (Eq. 19) fails and the front is an
# Airy function. With the travel time tau(h) = sum 1/c_n and the dispersion sum
# D(h) = sum 1/c_n**3 over the contacts above grain h (WKB, each contact crossed
# at its own speed), a source whose spectrum V(omega) is flat at low frequency gives
#
#     v(h, t) ~ c(h)**(-1/2) s(h)**(-1) Ai((tau(h) - t) / s(h)),   s = (D / 8)**(1/3).

AIRY_FIRST_MAX = -1.0187929716474710     # a'_1, the first maximum of Ai
AIRY_FIRST_ZERO = -2.3381074104597670    # a_1
AIRY_SECOND_MAX = -4.8200992111787350    # a'_3, the second (positive) maximum
AIRY_QUANTITIES = ("velocity", "displacement", "speed", "width", "rise_time")


def airy_shape() -> dict:
    """Numbers of the Airy front: where its lobes are, in units of s.

    ``peak_ratio`` Ai(a'_3)/Ai(a'_1): the second-leading velocity peak over the
    leading one; ``rise`` the climb from half height to the first maximum,
    ``fwhm`` the first lobe's full width at half maximum (both in x);
    ``lobe_area`` the integral of Ai from a_1 to infinity (the displacement at
    the end of the first velocity lobe, per unit of c**(-1/2)).
    """
    from scipy import integrate, optimize, special

    def ai(x):
        return special.airy(x)[0]
    top = ai(AIRY_FIRST_MAX)
    half = 0.5 * top
    right = optimize.brentq(lambda x: ai(x) - half, AIRY_FIRST_MAX, 3.0)   # before the peak
    left = optimize.brentq(lambda x: ai(x) - half, AIRY_FIRST_ZERO, AIRY_FIRST_MAX)
    area = integrate.quad(ai, AIRY_FIRST_ZERO, 30.0, limit=200)[0]
    return {"first_max": AIRY_FIRST_MAX, "first_value": float(top),
            "peak_ratio": float(ai(AIRY_SECOND_MAX) / top), "rise": right - AIRY_FIRST_MAX,
            "fwhm": right - left, "lobe_area": float(area)}


def front_scales(overlaps, eta, mass, p: float) -> dict:
    """The front's scales at grains h = 1..N from the static overlaps (N,).

    ``c`` (N,) the sound speed of contact h; ``tau`` and ``D`` the sums of
    1/c and 1/c**3 over contacts 1..h-1 (0 at h = 1), ``s = (D/8)**(1/3)``.
    """
    import numpy as np
    delta = np.asarray(overlaps, float)
    c = np.sqrt(p * eta * delta ** (p - 1.0) / mass)
    tau = np.concatenate([[0.0], np.cumsum(1.0 / c)[:-1]])
    dsum = np.concatenate([[0.0], np.cumsum(c ** -3.0)[:-1]])
    return {"h": np.arange(1, len(delta) + 1, dtype=float), "c": c, "tau": tau, "D": dsum,
            "s": (dsum / 8.0) ** (1.0 / 3.0)}


def front_curves(overlaps, eta, mass, p: float, sigma: float = 0.0) -> dict:
    """What the Airy front predicts at each grain, up to constant factors, for a
    source spectrum V ~ omega**sigma at the front's frequency ~ 1/s: velocity
    c**(-1/2) s**(-1-sigma), displacement c**(-1/2) s**(-sigma), rise time s,
    width c s, and the speed of the leading peak, 1 / d(tau + |a'_1| s)/dh
    (grains per unit time, absolute; the peak's place for sigma = 0)."""
    import numpy as np
    f = front_scales(overlaps, eta, mass, p)
    c, s = f["c"], f["s"]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_peak = f["tau"] - AIRY_FIRST_MAX * s
        speed = 1.0 / np.gradient(t_peak, f["h"])
        return {"h": f["h"], "velocity": c ** -0.5 * s ** (-1.0 - sigma),
                "displacement": c ** -0.5 * s ** -sigma,
                "rise_time": s, "width": c * s, "speed": speed, "t_peak": t_peak}


def front_exponents(p: float, sigma: float = 0.0) -> dict:
    """Deep-chain exponents of the Airy front for a source spectrum V ~ omega**sigma.

    With beta = 1 - 1/p, c ~ h**(beta/2) and D ~ h**(1 - 3 beta/2) (for p < 3):
    velocity -beta/4 - (1 + sigma)(1 - 3 beta/2)/3, displacement
    -beta/4 - sigma (1 - 3 beta/2)/3, rise time (1 - 3 beta/2)/3, width 1/3,
    speed beta/2. With sigma = 0 these are Eqs. 18-25 exactly.
    """
    beta = 1.0 - 1.0 / p
    d = max(1.0 - 1.5 * beta, 0.0) / 3.0
    return {"velocity": -beta / 4.0 - (1.0 + sigma) * d, "displacement": -beta / 4.0 - sigma * d,
            "speed": beta / 2.0, "rise_time": d, "width": beta / 2.0 + d}


def continuum_source_power(p: float) -> float:
    """sigma of the continuum's source: an impulse on the free end of a string with
    tension ~ h**(1 - 1/p) puts V(omega) ~ omega**(1/2 - 1/(p + 1)) into the
    far field (the Hankel solution of Eq. 15 matched to the end's momentum)."""
    return 0.5 - 1.0 / (p + 1.0)
