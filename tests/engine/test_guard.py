"""Run-time guards: a run that blows up stops, names its cause, suggests a step,
and leaves nothing that reads as a result."""

import json
import math

import numpy as np
import pytest

from granchain import Scene, cli, plan
from granchain.cli import commands
from granchain.engines import guard, reference
from granchain.errors import StabilityError
from granchain.jobs import run as pipeline
from granchain.model import energy
from granchain.model import plan as plan_module


def _start(pl):
    psi, v = reference.initial_state([pl])
    return psi[0], v[0]


def test_each_cause_is_named():
    pl = plan(Scene(grains=50, v_impulse=1e-2))
    psi, v = _start(pl)
    g = guard.Guard(pl, psi, v)
    assert g.check(psi, v) is None
    bad = psi.copy()
    bad[10] = np.nan
    assert "no longer finite" in g.check(bad, v)
    squeezed = psi.copy()
    squeezed[:25] += 1.2 * pl.bounds.max_overlap   # contact 25 pressed past the table's range
    assert "beyond the contact table" in g.check(squeezed, v)
    hot = v.copy()
    hot[0] *= 1.2                              # energy up by 44 % of the impulse's
    assert "total energy moved by 0.44" in g.check(psi, hot)


def test_the_excess_energy_is_the_impulse_energy_at_the_start():
    # the deck's rounded equilibrium stores ~ulp-sized overlaps errors: B ~ k ulp**2, nothing
    pl = plan(Scene(grains=300, v_impulse=1e-3))
    psi, v = _start(pl)
    assert energy.excess_energy(pl, psi, v) == pytest.approx(energy.impulse_energy(pl),
                                                             rel=1e-12)


def test_the_reference_conserves_energy_within_the_guard():
    pl = plan(Scene(grains=200, v_impulse=1e-2))
    res = reference.run(pl)
    # Verlet's energy error is ~(omega dt)**2 of the signal's energy; at the budget's step
    # (omega dt ~ 0.01) that is ~1e-5, four orders inside the threshold
    assert 0 < res.energy_error < 1e-4 < guard.ENERGY_THRESHOLD


@pytest.fixture
def unchecked_step(monkeypatch):
    """Lets a scene take a step beyond its stability limit, as a run that blows up needs:
    the planner's refusal is lifted, every other part of the plan is made as usual."""
    monkeypatch.setattr(plan_module, "STEP_LIMIT", math.inf)
    return float


def test_the_reference_stops_when_it_blows_up(unchecked_step):
    s = Scene(grains=100, v_impulse=1e-2, engine="reference")
    pl = plan(s)
    limit = 2.0 / pl.bounds.omega_max
    bad = plan(s.replace(timestep=unchecked_step(3.0 * limit)))
    assert bad.dt == 3.0 * limit > bad.bounds.stability_limit
    with pytest.raises(StabilityError) as err:
        reference.run(bad)
    assert err.value.engine == "reference" and err.value.step <= bad.steps
    assert err.value.suggested_timestep <= pl.budget.auto_timestep
    assert "try timestep=" in str(err.value)


@pytest.mark.lammps
@pytest.mark.parametrize("engine", ["reference", "lammps"])
def test_a_run_that_blows_up_keeps_earlier_results(tmp_path, unchecked_step, engine, monkeypatch,
                                                     capsys):
    out = tmp_path / "run"
    good = Scene(grains=100, v_impulse=1e-2, engine=engine)
    assert pipeline.run(good, out).status == "ok"
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    pl = plan(good)
    limit = 2.0 / pl.bounds.omega_max
    monkeypatch.setattr(commands, "scene_from_args",
                        lambda args: good.replace(timestep=unchecked_step(3.0 * limit)))
    code = cli.main(["run", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1
    assert "became unstable" in err[0] and "try --timestep" in err[0] and "untouched" in err[0]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    failed = tmp_path / "run.failed"
    record = json.loads((failed / "scene.json").read_text())
    assert record["status"] == "unstable" and record["failure"]["kind"] == "unstable"
    assert record["failure"]["suggested_timestep"] <= pl.budget.auto_timestep
    # nothing measured is left in the failed record, and no staging folder survives
    assert not any((failed / f).exists() for f in ("probes.npz", "peaks.csv", "fit.json"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run", "run.failed"]


@pytest.mark.lammps
def test_a_good_run_records_its_energy(tmp_path):
    res = pipeline.run(Scene(grains=300, v_impulse=1e-2), tmp_path / "ok")
    assert res.status == "ok", res.message
    record = json.loads((res.out / "scene.json").read_text())["energy"]
    # both engines: Verlet at the budget's step, ~(omega dt)**2 ~ 1e-5 of the impulse's energy
    assert record["lammps"]["status"] == "passed" and record["lammps"]["max_rel_error"] < 1e-4
    assert record["reference_max_rel_error"] < 1e-4
    assert record["lammps"]["rounding_floor"] < 1e-3
