"""The compiled kernels against the NumPy specification, every scheme and law,
over whole runs (tests/unit/test_kernels.py checks one scheme on a short run).

The kernels do the NumPy code's floating-point operations in the same order,
so where the law has an exact fast path (p = 3/2, 2, 1: sqrt, products) the two
agree to the last bit. For a general p NumPy's vectorised ``power`` and libm's
``pow`` may round a force differently by one ulp; those differences, 1e-16 of a
force each, add up over a run like a random walk, to ~1e-12 of the signal here
(measured 5e-12): the bound 1e-10 allows twenty times that.
"""

import numpy as np
import pytest

from granchain import Scene, plan
from granchain.engines import reference
from granchain.engines.reference import kernels

pytestmark = pytest.mark.skipif(not kernels.available, reason="numba is not installed")

LAWS = {"3/2": Scene(grains=200, v_impulse=0.01), "2": Scene(grains=150, p=2.0, v_impulse=1.0),
        "1": Scene(grains=150, p=1.0)}
GENERAL = Scene(grains=150, p=1.2, v_impulse=0.01)
RECORDED = ("velocity", "displacement", "snapshot_velocity")


@pytest.mark.parametrize("scheme", sorted(reference.SCHEMES))
@pytest.mark.parametrize("law", sorted(LAWS))
def test_compiled_is_the_numpy_code_bit_for_bit(scheme, law):
    pl = plan(LAWS[law])
    for win in (False, True):
        spec, fast = (reference.run(pl, scheme=scheme, window=win, kernel=k)
                      for k in ("numpy", "compiled"))
        for name in RECORDED:
            assert np.array_equal(getattr(spec.trajectory, name),
                                  getattr(fast.trajectory, name)), (scheme, law, win, name)
        assert np.array_equal(spec.final_psi, fast.final_psi)
        assert np.array_equal(spec.final_velocity, fast.final_velocity)
        assert spec.atom_steps == fast.atom_steps


@pytest.mark.parametrize("scheme", sorted(reference.SCHEMES))
def test_compiled_general_power_agrees_to_rounding(scheme):
    pl = plan(GENERAL)
    spec, fast = (reference.run(pl, scheme=scheme, kernel=k) for k in ("numpy", "compiled"))
    scale = np.abs(spec.trajectory.velocity).max()
    assert np.abs(spec.trajectory.velocity - fast.trajectory.velocity).max() <= 1e-10 * scale
    assert np.abs(spec.final_psi - fast.final_psi).max() <= 1e-10 * np.abs(spec.final_psi).max()
