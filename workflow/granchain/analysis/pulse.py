"""What a physicist reads off a chain's leading pulse, in the output's units.

``measures(plan, peaks, force)``: the pulse's speed (``pulse_speed``: the
slope of the probes' equilibrium positions against the times of their
leading peaks, fitted over the deeper half of the probes the peak reached,
so a length per time: m/s for beads), the deepest probe it reached
(``deepest_probe``), the leading peak's velocity there (``peak_velocity``)
and the largest force a sensor bead there reads (``peak_force``: the mean of
its two contact forces, None where the scene records no forces).
"""

from __future__ import annotations

import numpy as np

MIN_POINTS = 2


def centres(plan) -> np.ndarray:
    """Equilibrium position of the centre of every grain the run integrates,
    from the first, along the chain, in the output's units: neighbours sit
    their radii apart, less the static overlap of their contact."""
    st = plan.statics
    d = st.diameters if st.diameters is not None else np.full(st.grains, float(plan.scene.diameter))
    gaps = 0.5 * (d[:-1] + d[1:]) - st.overlaps[:st.grains - 1]
    z = np.concatenate([[0.0], np.cumsum(gaps)])
    return z * (st.units.length if st.units.system == "si" else 1.0)


def measures(plan, peaks, force: np.ndarray | None) -> dict:
    """The leading pulse's measures (see the module); None where the pulse
    reached too few probes to say."""
    reached = np.flatnonzero(np.isfinite(peaks.t_peak) & np.isfinite(peaks.v_peak))
    out = {"pulse_speed": None, "deepest_probe": None, "peak_velocity": None, "peak_force": None}
    if len(reached) == 0:
        return out
    deepest = int(reached[-1])
    out["deepest_probe"] = int(peaks.grain[deepest])
    out["peak_velocity"] = float(peaks.v_peak[deepest])
    if force is not None:
        out["peak_force"] = float(np.max(force[:, deepest]))
    deep = reached[len(reached) // 2:]
    deep = deep[peaks.grain[deep] > plan.statics.first_grain]
    if len(deep) >= MIN_POINTS:
        z = centres(plan)[plan.statics.index(peaks.grain[deep])]
        out["pulse_speed"] = float(np.polyfit(peaks.t_peak[deep], z, 1)[0])
    return out
