"""The default scene against theory and against the reference: the numbers the
workflow promises (p = 3/2, v_i = 1e-3, 3000 grains; ~10 s)."""

import pytest

from granchain import Scene
from granchain.jobs import run as pipeline

# theory (Eqs. 11, 18, 22, 24, 25) with the tolerances the workflow is held to;
# they exceed the fits' own errors (stderr + systematic ~0.002) and cover the
# pre-asymptotic drift of the displacement and width definitions (~0.01)
EXPECTED = {"velocity": (-0.25, 0.005), "speed": (1 / 6, 0.005),
            "displacement": (-1 / 12, 0.01), "rise_time": (1 / 6, 0.01), "width": (1 / 3, 0.015)}


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    rec = pipeline.run(Scene(), tmp_path_factory.mktemp("default") / "weak")
    assert rec.status == "ok", rec.message      # a failed run used to raise here
    return rec


@pytest.mark.parametrize("quantity", sorted(EXPECTED))
def test_default_scene_exponents(default_run, quantity):
    target, tol = EXPECTED[quantity]
    fit = default_run.summary()["exponents"][quantity]
    assert fit is not None
    assert abs(fit["exponent"] - target) <= tol, fit


def test_default_scene_crosscheck(default_run):
    """LAMMPS against the reference at the budget's step: what remains is LAMMPS's
    rounding of absolute coordinates (1.3e-5 measured; it grows as the step
    shrinks), within the budget's engine share of 3.5e-5."""
    cc = default_run.summary()["crosscheck"]
    assert cc["status"] == "passed" and cc["max_rel_velocity_diff"] <= 2e-5
    assert cc["tolerance"] == pytest.approx(0.35e-4)


def test_default_scene_records_its_budget(default_run):
    budget = default_run.summary()["scene"]["derived"]["error_budget"]
    assert budget["tolerance"] == 1e-4
    assert budget["predicted"]["total"] <= 1e-4
    assert budget["choice"]["timestep"] == default_run.summary()["scene"]["derived"]["timestep"]
