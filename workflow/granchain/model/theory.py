"""What theory says: the weak-impulse exponents (Sec. III) and wave speeds.

Exponents are of power laws in depth ``h`` (grain index from the top):
``A ~ h**displacement``, ``v ~ h**velocity`` and so on. Speeds are in grains
per unit time, in the scene's own units.
"""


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
