"""Run-time guards in whole runs: a run that blows up keeps the earlier results
and names its cause; a good run records its energy."""

import json
import math

import pytest

from granchain import Scene, cli, plan
from granchain.cli import commands
from granchain.jobs import run as pipeline
from granchain.model import plan as plan_module


@pytest.fixture
def unchecked_step(monkeypatch):
    """Lets a scene take a step beyond its stability limit, as a run that blows up needs:
    the planner's refusal is lifted, every other part of the plan is made as usual."""
    monkeypatch.setattr(plan_module, "STEP_LIMIT", math.inf)
    return float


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


def test_a_good_run_records_its_energy(tmp_path):
    res = pipeline.run(Scene(grains=300, v_impulse=1e-2), tmp_path / "ok")
    assert res.status == "ok", res.message
    record = json.loads((res.out / "scene.json").read_text())["energy"]
    # both engines: Verlet at the budget's step, ~(omega dt)**2 ~ 1e-5 of the impulse's energy
    assert record["lammps"]["status"] == "passed" and record["lammps"]["max_rel_error"] < 1e-4
    assert record["reference_max_rel_error"] < 1e-4
    assert record["lammps"]["rounding_floor"] < 1e-3
