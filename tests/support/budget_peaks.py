"""The leading peaks of a reference run and their error against a converged
one (shared by the budget's tests)."""

import numpy as np

from granchain.analysis import observables
from granchain.engines import reference
from granchain.model.plan import plan


def reference_peaks(scene, scheme="verlet"):
    tr = reference.run(plan(scene), scheme=scheme).trajectory
    return observables.measure_probes(tr.time, tr.grain, tr.velocity, tr.displacement,
                                      scene.v_impulse)


def peak_error(pk, ref):
    ok = np.isfinite(ref.v_peak) & (ref.grain > 1)
    return float(np.max(np.abs(pk.v_peak[ok] / ref.v_peak[ok] - 1.0)))
