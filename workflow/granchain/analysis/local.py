"""Local power-law exponents ``alpha(h) = d ln y / d ln h``, with uncertainties.

A power law fitted over a range of depths is one number; the data's slope in
log-log may move across that range. ``local_exponents`` measures it at every
point: the least-squares slope of ``ln y`` against ``ln h`` over the points
within a factor ``WINDOW`` of that depth either way (the same factor by which
``fits`` moves the ends of a fit range), and the slope's standard error from
the residuals. A point whose window holds fewer than ``MIN_POINTS`` points
gets no estimate. ``drift`` is the spread (largest minus smallest) of the
local exponent over a fit range: how far the data over that range are from one
power law.

>>> import numpy as np
>>> h = np.geomspace(10, 1e4, 40)
>>> d, a, e = local_exponents(h, 3.0 * h ** -0.25)
>>> bool(np.allclose(a, -0.25)) and bool(np.all(e < 1e-12))
True
"""

from __future__ import annotations

import math

import numpy as np

WINDOW = 1.5        # each side, a factor in depth (fits.SHIFT)
MIN_POINTS = 3      # a slope and a residual


def _clean(h, y):
    h, y = np.asarray(h, float), np.asarray(y, float)
    ok = np.isfinite(h) & np.isfinite(y) & (h > 0) & (y > 0)
    order = np.argsort(h[ok])
    return h[ok][order], y[ok][order]


def slope(x: np.ndarray, z: np.ndarray) -> tuple[float, float]:
    """(slope, standard error) of z against x by least squares; NaN error
    with only two points."""
    xm = x.mean()
    sxx = float(np.sum((x - xm) ** 2))
    if sxx == 0.0:
        return math.nan, math.nan
    b = float(np.sum((x - xm) * (z - z.mean())) / sxx)
    resid = z - z.mean() - b * (x - xm)
    dof = len(x) - 2
    err = math.sqrt(float(np.sum(resid ** 2)) / dof / sxx) if dof > 0 else math.nan
    return b, err


def local_exponents(h, y, window: float = WINDOW,
                    min_points: int = MIN_POINTS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(depth, local exponent, standard error) at every usable point of y(h).

    Each point's window is ``h / window <= h' <= h * window``; the depth
    reported is the geometric mean of the window's points (the slope's centre).
    Points within a factor ``sqrt(window)`` of either end of the data are
    dropped: their window would be lopsided, and a lopsided slope is biased
    wherever the exponent moves.
    """
    if not window > 1.0:
        raise ValueError(f"window must be > 1, not {window}")
    h, y = _clean(h, y)
    depth, alpha, err = [], [], []
    if len(h) < min_points:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    x, z = np.log(h), np.log(y)
    span = math.log(window)
    tol = 1e-9
    for i in range(len(h)):
        if x[i] - span < x[0] - span * 0.5 - tol or x[i] + span > x[-1] + span * 0.5 + tol:
            continue        # the window reaches less than half its span past an end
        m = np.abs(x - x[i]) <= span + tol
        if m.sum() < min_points:
            continue
        b, e = slope(x[m], z[m])
        depth.append(math.exp(float(x[m].mean())))
        alpha.append(b)
        err.append(e)
    return np.array(depth), np.array(alpha), np.array(err)


def drift(h, y, lo: float, hi: float, window: float = WINDOW) -> dict:
    """The local exponent's spread over ``lo <= h <= hi``: ``drift`` (max - min),
    ``min``, ``max``, ``points`` and the largest standard error among them (so a
    drift can be read against the noise of its estimates)."""
    h, y = np.asarray(h, float), np.asarray(y, float)
    m = (h >= lo) & (h <= hi)
    d, a, e = local_exponents(h[m], y[m], window)
    if len(a) == 0:
        return {"drift": math.nan, "min": math.nan, "max": math.nan, "points": 0,
                "stderr_max": math.nan}
    return {"drift": float(a.max() - a.min()), "min": float(a.min()), "max": float(a.max()),
            "points": int(len(a)), "stderr_max": float(np.nanmax(e)) if np.isfinite(e).any()
            else math.nan}

