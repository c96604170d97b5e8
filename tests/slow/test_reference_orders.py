"""The in-house schemes converge at their orders (Verlet 2, Gear-3 3, Yoshida-4 4)."""


import numpy as np
import pytest

from granchain.engines import reference
from granchain.model.plan import plan
from granchain.model.scene import Scene


def _final_error(scheme, k, ref, scene, T):
    h = T / round(T / (plan(scene).dt / k))
    r = reference.run(plan(scene.replace(timestep=h, duration=T)), scheme=scheme)
    return np.abs(r.final_velocity - ref.final_velocity).max() / scene.v_impulse


@pytest.mark.parametrize("scheme, order", [("verlet", 2), ("yoshida4", 4), ("gear3", 3)])
def test_schemes_converge_at_their_order(scheme, order):
    """Final velocities against the fourth-order scheme at 1/64 of the step: the
    observed order (log2 of the error ratio at halved steps) is the scheme's;
    Gear's settles from 3.5 towards 3 (its leading error term takes over)."""
    s = Scene(grains=100, v_impulse=1e-2, duration=3.0)
    dt = plan(s).dt
    fine = reference.run(plan(s.replace(timestep=dt / 64)), scheme="yoshida4")
    T = fine.steps * dt / 64
    e1, e2 = (_final_error(scheme, k, fine, s, T) for k in (1, 2))
    assert np.log2(e1 / e2) == pytest.approx(order, abs=0.6)
