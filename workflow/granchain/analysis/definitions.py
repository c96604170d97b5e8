"""Definitions of the leading displacement peak, side by side.

The paper reports a power law for "the leading peak of displacement" without
saying how the peak is picked. At one probe grain, from psi(t) (displacement
from equilibrium), v(t) and the sensor's contact force F(t), sampled every few
steps:

- ``first_max``: this project's definition (``observables``), the first local
  maximum of psi reaching half of the record's maximum;
- ``first_max_any``: the first local maximum of psi reaching ``ANY_FRACTION``
  of the record's maximum (a small precursor counts);
- ``record_max``: the largest psi of the whole record (up to the floor's echo);
- ``lobe_end``: psi where v first crosses zero downward after its leading
  peak, the area under the leading velocity lobe (equal to ``first_max`` when
  that lobe ends the displacement's rise);
- ``zero_lobe_max``: the largest psi inside its first positive lobe, bounded by
  psi's own zero crossings (from the arrival to the first return below zero,
  or the record's end); a crossing counts beyond ``NOISE`` of the record's
  largest |psi| (rounding leaves ~1e-10 of it ahead of the signal);
- ``half_swing``: half the swing from the leading maximum of psi to the next
  minimum, an oscillation amplitude;
- ``compression``: the leading peak of the contact-force excess F - F(0), the
  compression wave front's peak (in force units: its exponent is not the
  displacement's, it is here to show how far a definition can move it).

Every value is NaN where the leading pulse has not passed the probe.
"""

from __future__ import annotations

import numpy as np

from . import observables

ANY_FRACTION = 0.05
NOISE = 1e-4
NAMES = ("first_max", "first_max_any", "record_max", "lobe_end", "zero_lobe_max",
         "half_swing", "compression")


def _zero_down(v: np.ndarray, i: int) -> float:
    """Fractional sample index where v first falls through zero after sample i."""
    after = np.flatnonzero(v[i:] <= 0.0)
    if len(after) == 0:
        return np.nan
    j = i + int(after[0])
    if j == 0 or v[j - 1] == v[j]:
        return float(j)
    return j - 1 + v[j - 1] / (v[j - 1] - v[j])


def probe(v: np.ndarray, psi: np.ndarray, force: np.ndarray | None) -> dict:
    """Every definition at one probe (arrays over the samples)."""
    out = dict.fromkeys(NAMES, np.nan)
    iv, _, vh = observables.leading_peak(v)
    if iv < 0:
        return out
    i, _, height = observables.leading_peak(psi)
    out["first_max"] = height
    out["first_max_any"] = observables.leading_peak(psi, ANY_FRACTION)[2]
    out["record_max"] = float(np.max(psi))
    z = _zero_down(v, iv)
    if np.isfinite(z):
        out["lobe_end"] = float(np.interp(z, np.arange(len(psi)), psi))
    noise = NOISE * float(np.max(np.abs(psi)))
    start = int(np.argmax(psi > noise)) if np.any(psi > noise) else len(psi)
    back = np.flatnonzero(psi[start:] < -noise)
    end = start + int(back[0]) if len(back) else len(psi)
    if end > start:
        out["zero_lobe_max"] = float(np.max(psi[start:end]))
    if i >= 0:
        k = i + 1
        while k < len(psi) - 1 and not (psi[k] <= psi[k - 1] and psi[k] < psi[k + 1]):
            k += 1
        if k < len(psi) - 1:
            out["half_swing"] = 0.5 * (height - float(psi[k]))
    if force is not None:
        out["compression"] = observables.leading_peak(force - force[0])[2]
    return out


def measure(velocity, displacement, force, v_impulse: float) -> dict[str, np.ndarray]:
    """Each definition at every probe: arrays (P,) from (T, P) records; probes
    whose record stays below ``observables.REACH_FRACTION`` of the impulse are NaN."""
    n = velocity.shape[1]
    out = {k: np.full(n, np.nan) for k in NAMES}
    floor = observables.REACH_FRACTION * v_impulse
    for j in range(n):
        v = velocity[:, j]
        if not v_impulse > 0 or np.max(v) < floor:
            continue
        row = probe(v, displacement[:, j], None if force is None else force[:, j])
        for k in NAMES:
            out[k][j] = row[k]
    return out
