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
    with only two points. The slope is ``series.slope``'s expression; the residuals are
    taken about the means, where the fits take them about the intercept: the
    two standard errors differ by ~1e-11 relative, and each is kept as the
    published tables computed it."""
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



EXTRAPOLATE_DECADES = 1.5   # the deepest part of the data the deep limit is fitted to


def deep_limit(depth, alpha, decades: float = EXTRAPOLATE_DECADES) -> dict:
    """The local exponent's limit, from ``alpha(h) = alpha_inf + B h**-lam`` fitted by
    least squares to the estimates within ``decades`` of the deepest one.

    Returns ``limit``, its standard error ``stderr`` (from the fit's covariance,
    the residuals setting the scale: neighbouring estimates share data, so it is
    a lower bound), ``systematic`` (the largest change of the limit when the
    span fitted is a third of a decade shorter or longer), ``lam``, ``points``
    and ``from_depth``; NaN where the fit does not converge or finds no decay
    (``lam`` outside 0.05-3, a power so slow or so fast that the data cannot
    tell it from a constant).
    """
    main = _deep_fit(depth, alpha, decades)
    others = [_deep_fit(depth, alpha, decades + dx)["limit"] for dx in (-1 / 3, 1 / 3)]
    shifts = [abs(x - main["limit"]) for x in others if np.isfinite(x)]
    main["systematic"] = max(shifts) if shifts and np.isfinite(main["limit"]) else math.nan
    return main


def _deep_fit(depth, alpha, decades: float) -> dict:
    from scipy import optimize
    d, a = np.asarray(depth, float), np.asarray(alpha, float)
    ok = np.isfinite(d) & np.isfinite(a) & (d > 0)
    d, a = d[ok], a[ok]
    empty = {"limit": math.nan, "stderr": math.nan, "lam": math.nan, "points": 0,
             "from_depth": math.nan}
    if len(d) == 0:
        return empty
    lo = d.max() / 10 ** decades
    m = d >= lo
    d, a = d[m], a[m]
    if len(d) < 5:
        return {**empty, "points": int(len(d))}
    x = d / d.max()

    def model(x, limit, b, lam):
        return limit + b * x ** -lam

    try:
        p0 = (a[-1], a[0] - a[-1], 0.5)
        (limit, b, lam), cov = optimize.curve_fit(model, x, a, p0=p0, maxfev=20000)
    except (RuntimeError, ValueError, optimize.OptimizeWarning):
        return {**empty, "points": int(len(d)), "from_depth": float(lo)}
    if not (0.05 <= lam <= 3.0) or not np.all(np.isfinite(cov)):
        return {**empty, "points": int(len(d)), "from_depth": float(lo), "lam": float(lam)}
    return {"limit": float(limit), "stderr": float(math.sqrt(cov[0, 0])), "lam": float(lam),
            "points": int(len(d)), "from_depth": float(lo)}
