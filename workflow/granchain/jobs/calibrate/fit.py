"""The fit: bounded least squares on the reference engine, and what its
uncertainties are worth (docs/calibration.md).

The unknowns are the ``--fit`` parameters and the trigger offset, each mapped
onto [0, 1] between its bounds. A residual is ``(model - data) / sigma`` at
every sample of every sensor, ``sigma`` that sensor's noise estimated from
the data (``data.noise_rms``). scipy's ``least_squares`` (trust region
reflective, within the bounds) minimises their sum of squares with a
forward-difference Jacobian. At the optimum:

- covariance: ``s2 (J^T J)^-1``, ``s2`` the residual variance per degree of
  freedom, so the errors hold whatever the noise's true scale;
- identifiability: along each singular direction of the Jacobian (on the
  [0, 1] scale) the data fix the unknowns to ``sqrt(s2) / singular value``; a
  direction they fix no better than ``FLAT`` of the bounds' width is one the
  data cannot see, and the unknowns in it are reported as not determined,
  with the direction (which combination moves freely);
- a bound active at the optimum is said, as its error is then a lower bound.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .data import noise_rms

FLAT = 0.1               # a direction known no better than this share of the bounds: flat
IN_FLAT = 0.3            # a parameter with this much weight in a flat direction is not determined
DIFF_STEP = 1e-4         # the Jacobian's step, on the [0, 1] scale of the bounds


@dataclasses.dataclass
class Fitted:
    values: np.ndarray           # the parameters, then the offset (SI)
    stderr: np.ndarray           # NaN where not determined
    correlation: np.ndarray
    determined: np.ndarray       # bool, per unknown
    flat: list                   # each flat direction: {name: weight}
    active: list                 # names at a bound
    chi2: float
    dof: int
    s2: float
    status: str


class Problem:
    """The unknowns of ``model`` and its residuals; ``names`` and bounds by unknown."""

    def __init__(self, model, fixed: dict | None = None):
        self.model = model
        self.fixed = dict(fixed or {})       # unknown index -> a value held (the profile)
        lo = [p.lo for p in model.parameters]
        hi = [p.hi for p in model.parameters]
        self.names = [p.text.partition("=")[0] for p in model.parameters]
        if model.offset_bounds is not None:
            lo.append(model.offset_bounds[0])
            hi.append(model.offset_bounds[1])
            self.names.append("time_offset")
        self.lo, self.hi = np.array(lo, float), np.array(hi, float)
        # a noiseless trace (the engine's own) still weighs by its size
        self.sigma = {s.name: max(noise_rms(s.values), 1e-12 * float(np.max(np.abs(s.values))),
                                  1e-300) for s in model.traces.sensors}

    @property
    def size(self) -> int:
        return len(self.lo)

    def full(self, u: np.ndarray) -> np.ndarray:
        """The unknowns in SI from their free part ``u`` on [0, 1]."""
        free = [i for i in range(self.size) if i not in self.fixed]
        x = np.empty(self.size)
        x[free] = self.lo[free] + np.asarray(u) * (self.hi[free] - self.lo[free])
        for i, v in self.fixed.items():
            x[i] = v
        return x

    def scaled(self, x: np.ndarray) -> np.ndarray:
        free = [i for i in range(self.size) if i not in self.fixed]
        return (np.asarray(x)[free] - self.lo[free]) / (self.hi[free] - self.lo[free])

    def residuals(self, u) -> np.ndarray:
        x = self.full(u)
        n = len(self.model.parameters)
        offset = x[n] if self.size > n else 0.0
        got = self.model.predict(x[:n], offset)
        return np.concatenate([(got[s.name] - s.values) / self.sigma[s.name]
                               for s in self.model.traces.sensors])


def solve(problem: Problem, x0: np.ndarray):
    """scipy's least_squares from ``x0`` (SI): the result, on the [0, 1] scale."""
    from scipy.optimize import least_squares
    u0 = np.clip(problem.scaled(x0), 0.0, 1.0)
    return least_squares(problem.residuals, u0, bounds=(0.0, 1.0), method="trf",
                         diff_step=DIFF_STEP, x_scale=1.0, xtol=1e-10, ftol=1e-12, gtol=1e-10,
                         max_nfev=200)


def analyse(problem: Problem, result) -> Fitted:
    """Values, errors, correlation, identifiability and active bounds at ``result``."""
    x = problem.full(result.x)
    J = np.asarray(result.jac, float)
    m, n = J.shape
    chi2 = float(result.fun @ result.fun)
    dof = max(m - n, 1)
    s2 = chi2 / dof
    _, sv, vt = np.linalg.svd(J, full_matrices=False)
    with np.errstate(divide="ignore"):
        spread = np.sqrt(s2) / sv
    flat = [vt[k] for k in range(len(sv)) if not spread[k] < FLAT]
    determined = np.ones(n, bool)
    for v in flat:
        determined &= np.abs(v) < IN_FLAT
    scale = problem.hi - problem.lo
    cov = np.full((n, n), np.nan)
    if determined.any():
        keep = np.flatnonzero(determined)
        sub = J[:, keep]
        cov_keep = s2 * np.linalg.pinv(sub.T @ sub)
        cov[np.ix_(keep, keep)] = cov_keep
    stderr = np.sqrt(np.diag(cov)) * scale
    with np.errstate(invalid="ignore", divide="ignore"):
        d = np.sqrt(np.diag(cov))
        corr = cov / np.outer(d, d)
    active = [problem.names[i] for i in range(n) if result.active_mask[i] != 0]
    flats = [{problem.names[i]: float(v[i]) for i in range(n) if abs(v[i]) >= 0.05} for v in flat]
    status = "ok" if result.success else f"not converged: {result.message}"
    return Fitted(x, stderr, corr, determined, flats, active, chi2, dof, s2, status)
