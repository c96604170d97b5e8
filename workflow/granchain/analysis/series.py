"""What every table of peaks shares: which column holds which quantity, the
least-squares slope in log-log, and where a curve crosses a level.

``COLUMNS`` maps each fitted quantity to its column of ``peaks.csv`` (and the
attribute of ``observables.Peaks``); the width is measured on the snapshots'
lobes (``Peaks.width_depth``, ``width_grains``) and only interpolated to the
probes in its ``width`` column. ``slope`` is the least-squares line of the
fits (``local.slope`` takes its residuals about the means, see there);
``crossing`` the one interpolation in ln h of ``crossover`` and of the
asymptotics' statements.
"""

from __future__ import annotations

import math

import numpy as np

QUANTITIES = ("velocity", "displacement", "speed", "width", "rise_time")
COLUMNS = {"velocity": "v_peak", "displacement": "a_peak", "speed": "speed",
           "width": "width", "rise_time": "rise_time"}
PROBE_QUANTITIES = ("velocity", "displacement", "speed", "rise_time")   # measured at the probes


def slope(x: np.ndarray, z: np.ndarray) -> tuple[float, float, float] | None:
    """(slope b, its standard error, intercept a) of ``z = a + b x`` by least
    squares; None where x does not vary. The error is NaN with two points."""
    xm = x.mean()
    sxx = float(np.sum((x - xm) ** 2))
    if sxx == 0.0:
        return None
    b = float(np.sum((x - xm) * (z - z.mean())) / sxx)
    a = float(z.mean() - b * xm)
    resid = z - (a + b * x)
    dof = len(x) - 2
    stderr = math.sqrt(float(np.sum(resid ** 2)) / dof / sxx) if dof > 0 else math.nan
    return b, stderr, a


def crossing(depth, values, k: int, level: float) -> float:
    """Where ``values`` passes ``level`` between points ``k - 1`` and ``k``,
    interpolated linearly in ln(depth)."""
    v0, v1 = values[k - 1], values[k]
    x0, x1 = np.log(depth[k - 1]), np.log(depth[k])
    return float(np.exp(x0 + (level - v0) / (v1 - v0) * (x1 - x0)))
