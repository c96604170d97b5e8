"""Dissipative contacts in LAMMPS (pair granular, hertz with damping viscoelastic
or coeff_restitution and limit_damping), cross-checked against the reference:
the example scene files, the paper's chain with constant restitution, a bead
bouncing on the floor against the closed forms, and a cross-check that fails
when the damping is 1 % off."""

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from granchain import Scene, inputs, plan
from granchain.engines import registry
from granchain.engines.lammps import damping as lammps_damping
from granchain.jobs import run as pipeline
from granchain.model import dissipation
from granchain.model.layout import layout

import spied_run

SCENES = Path(__file__).resolve().parents[2] / "docs" / "scenes"
ETA = 5657.0


@pytest.mark.parametrize("name", ["damped", "bouncing"])
def test_the_example_scene_files_run_and_crosscheck(tmp_path, name):
    scene = inputs.load_file(SCENES / f"{name}.toml")
    assert scene.dissipative
    rec = pipeline.run(scene, tmp_path / name)
    assert rec.ok, rec.failure
    assert rec.crosscheck["status"] == "passed"
    assert rec.crosscheck["max_rel_velocity_diff"] < rec.crosscheck["tolerance"]
    # energy.csv: the parts at t = 0, the snapshots and the end; their total stays
    # the impulse's (the guard's E + W = E(0), measured to ~1e-4) while the
    # dissipated work grows
    rows = list(csv.DictReader(open(tmp_path / name / "energy.csv")))
    total = np.array([float(r["total"]) for r in rows])
    work = np.array([float(r["dissipated"]) for r in rows])
    assert len(rows) >= 3 and np.all(np.abs(total / total[0] - 1) < 1e-3)
    assert work[0] == 0.0 and np.all(np.diff(work) >= 0) and work[-1] > 0.05 * total[0]
    assert (tmp_path / name / "energy.png").stat().st_size > 10_000
    doc = json.loads((tmp_path / name / "scene.json").read_text())
    assert doc["damping"]["lammps_pair"] == "granular"
    assert len(doc["energy"]["at_snapshots"]) == len(rows)


def test_an_elastic_run_writes_no_energy_file(tmp_path):
    rec = pipeline.run(Scene(grains=100, v_impulse=1e-3), tmp_path / "elastic")
    assert rec.ok and not (tmp_path / "elastic" / "energy.csv").exists()
    assert "damping" not in json.loads((tmp_path / "elastic" / "scene.json").read_text())


def elastic_step(grains: int) -> float:
    """The undamped chain's step: the engines agree at any step, and the damped
    budget's (first order, docs/dissipation.md) would take ten times the steps."""
    return plan(Scene(grains=grains, v_impulse=1e-3)).dt


@pytest.mark.parametrize("damping", [dict(restitution=0.9), dict(dissipation_time=1e-3)])
def test_the_papers_chain_with_damped_contacts_crosschecks(tmp_path, damping):
    # the compact deck in LAMMPS's granular contact, wound into lanes (model.layout)
    pl = plan(Scene(grains=600, v_impulse=1e-3, timestep=elastic_step(600), **damping))
    assert pl.pair == "granular"
    rec = pipeline.run(pl, tmp_path / "chain")
    assert rec.ok, rec.failure
    assert rec.crosscheck["max_rel_velocity_diff"] < 3.5e-5


def test_the_wound_deck_runs_the_straight_chain_closer_to_the_reference(tmp_path):
    """The same damped chain on the wound deck and on the straight one: LAMMPS
    moves the grains alike (to the straight deck's rounding), and the wound
    deck's coordinates, a lane long rather than half the chain, leave LAMMPS
    closer to the reference (measured on this chain: 3.4e-8 of the peak,
    against 6.7e-7 straight)."""
    pl = plan(Scene(grains=600, v_impulse=1e-3, restitution=0.9))      # the budget's step
    runs = {wind: spied_run.run(pipeline.Prepared(pl, layout(pl, wind=wind)), tmp_path / str(wind))
            for wind in (True, False)}
    (wound, lam_w, ref), (straight, lam_s, ref_s) = runs[True], runs[False]
    assert layout(pl).wound and wound.ok and straight.ok
    assert np.array_equal(ref.velocity, ref_s.velocity)        # one start, one reference
    peak = np.abs(ref.velocity).max(axis=0)
    off_wound = (np.abs(lam_w.velocity - ref.velocity).max(axis=0) / peak).max()
    off_straight = (np.abs(lam_s.velocity - ref.velocity).max(axis=0) / peak).max()
    apart = (np.abs(lam_w.velocity - lam_s.velocity).max(axis=0) / peak).max()
    assert apart < 1.5 * off_straight
    assert off_wound < off_straight / 4, (off_wound, off_straight)
    assert wound.crosscheck["max_rel_velocity_diff"] == pytest.approx(off_wound)


def lammps_bounce(tmp_path, v, **damping) -> float:
    """Restitution of one grain thrown at the floor in LAMMPS (no gravity)."""
    scene = Scene(grains=1, gravity=0.0, v_impulse=v, probes=4, snapshots=0, **damping)
    contact_time = 3.22 * (1.0 / (ETA ** 2 * v)) ** 0.2
    pl = plan(scene.replace(duration=3.0 * contact_time))
    res = registry.get("lammps").run(pl, tmp_path / f"b{v:g}")
    traj = res.trajectory
    return float(-traj.velocity[-1, 0] / v)


def test_a_bead_bounces_off_the_floor_with_the_laws_restitution(tmp_path):
    # constant restitution at three speeds, to the step's error (1e-3 asked; the
    # reference's is 1.1e-4 at the plan's step)
    got = [lammps_bounce(tmp_path, v, restitution=0.8) for v in (1e-3, 1e-1, 10.0)]
    assert np.allclose(got, 0.8, atol=1e-3), got
    # viscoelastic over a factor 1e4 in speed (b = 0.075 to 0.48): LAMMPS's eta_n0
    # mapping against the clipped collision
    a = 0.01
    for v in (1e-4, 1e-2, 1.0):
        _, b = dissipation.ramirez(a, ETA, 1.0, v)
        assert lammps_bounce(tmp_path, v, dissipation_time=a) == pytest.approx(
            dissipation.collision(float(b), 0.5, 1.5), abs=3e-4), v


def test_a_damping_one_percent_off_fails_the_crosscheck(tmp_path, monkeypatch):
    real = lammps_damping.damping_coefficient

    def off(plan, kn, m_eff, a):
        return real(plan, kn, m_eff, a) * 1.01
    monkeypatch.setattr(lammps_damping, "damping_coefficient", off)
    import granchain.engines.lammps.script as script
    monkeypatch.setattr(script, "damping_coefficient", off)
    rec = pipeline.run(Scene(grains=300, v_impulse=1e-3, dissipation_time=3e-3,
                             timestep=elastic_step(300)), tmp_path / "off")
    assert rec.status == "crosscheck_failed"
    assert rec.crosscheck["max_rel_velocity_diff"] > 3.5e-5


def test_lepton_and_other_exponents_are_refused_for_lammps():
    from granchain import InputError
    with pytest.raises(InputError, match="pair granular carries it"):
        plan(Scene(grains=100, restitution=0.9, pair="lepton"))
    with pytest.raises(InputError, match=r"p = 1.5 \("):
        plan(Scene(grains=100, p=2.0, restitution=0.9))
    assert plan(Scene(grains=100, p=2.0, restitution=0.9, engine="reference")).damping is not None


def test_lammps_still_catches_a_blow_up_of_a_dissipative_chain(tmp_path):
    # far too long a step for so strong a damping (A = 1 at dt = 3e-3; the budget
    # would take 1e-7): LAMMPS's grains reach 7e4 times the impulse's velocity. Its
    # granular model tallies no energy, so its check becomes one-sided: no state of
    # a chain that only loses energy holds more kinetic energy than the impulse gave
    from granchain import StabilityError
    from granchain.engines.lammps import deck
    pl = plan(Scene(grains=50, v_impulse=1e-3, dissipation_time=1.0, timestep=3e-3))
    deck.write(pl, tmp_path)
    with registry.get("lammps").start(pl, tmp_path) as running:
        running.wait()
        with pytest.raises(StabilityError, match="kinetic energy reached"):
            running.energy()
    # and a run at the budget's step passes the same check
    ok = plan(Scene(grains=50, v_impulse=1e-3, dissipation_time=1e-3))
    (tmp_path / "ok").mkdir()
    deck.write(ok, tmp_path / "ok")
    with registry.get("lammps").start(ok, tmp_path / "ok") as running:
        running.wait()
        record = running.energy()
    assert record["status"] == "passed" and record["max_kinetic_over_impulse"] <= 1.0 + 1e-9
