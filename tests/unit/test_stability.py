"""The stability map's machinery against closed forms: the linear chain's
Verlet limit, each condition of a blow-up, refused cells, unknown engines."""

import math

import pytest

from granchain import cli
from granchain.engines import registry
from granchain.errors import InputError
from granchain.jobs import stress as stability
from granchain.model.plan import Plan


def _linear_chain_limit(pl: Plan) -> float:
    """Verlet's exact stability limit 2/omega_N for the linear chain (p = 1) of N
    grains, free top and fixed floor: omega_j = 2 sqrt(k/m) sin((2j - 1) pi / (4N + 2))."""
    n, s = pl.grains, pl.scene
    return 2.0 / (2.0 * math.sqrt(s.eta / s.mass) * math.sin((2 * n - 1) * math.pi / (4 * n + 2)))


def reference_trial(pl: Plan, dt: float, scheme: str):
    """One trial of the in-house ``scheme`` at ``dt``, as the map runs it: the
    trial's length and checks (cause or None, step, worst energy error, record)."""
    with registry.get(scheme).trials(pl) as trials:
        return trials.run(dt, stability.trial_steps(pl, dt), stability.CHECK_EVERY)


@pytest.mark.parametrize("grains", [10, 40])
def test_verlet_limit_on_the_linear_chain(grains):
    # v_i = 1e-3 never opens a contact (dynamic bound < m g / eta), so p = 1 is exactly linear
    s = stability.map_scene(1.0, 1e-3, grains)
    exact = _linear_chain_limit(s)
    found = stability.largest_stable_step(lambda dt: reference_trial(s, dt, "verlet"),
                                          s.bounds.stability_limit)
    # the estimate 2/omega_max is the linear chain's bound sin -> 1: within 1.2 % of exact here
    assert 0.98 < s.bounds.stability_limit / exact <= 1.0
    # never stable past the true limit; below it the energy criterion may cut in first (the
    # impulse excites every mode, and Verlet's energy error at omega dt = 2 diverges):
    # measured 0.67 and 0.69 of the limit
    assert 0.5 * exact < found["dt_max"] <= exact
    assert found["dt_unstable"] / found["dt_max"] <= 1.0 + 1.01 * stability.RESOLUTION
    assert reference_trial(s, 1.05 * exact, "verlet")[0] is not None


def test_a_step_past_the_limit_is_caught_by_each_condition():
    s = stability.map_scene(1.5, 1e-2, 40)
    cause = reference_trial(s, 3.0 * s.bounds.stability_limit, "verlet")[0]
    assert cause is not None and ("energy" in cause or "table" in cause or "finite" in cause)
    assert reference_trial(s, s.budget.auto_timestep, "verlet")[0] is None


def test_refused_cells_are_marked(tmp_path):
    rows = stability.map_cell(1.5, 1e4, ["verlet"], 100, tmp_path)
    assert rows[0]["status"] == "refused" and "validity" in rows[0]["reason"]


def test_unknown_engine_is_named():
    with pytest.raises(InputError) as err:
        stability.parse_engines("verlet,rk4")
    # the library names the parameter; the CLI prints it as its flag
    assert err.value.option == "engines" and err.value.value == "rk4"
    assert cli.flag(err.value.option) == "--engines"
