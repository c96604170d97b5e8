"""Dissipative contacts in the reference integrator, against closed forms: a
bead on a flat without gravity (the viscoelastic restitution against the
clipped collision and Ramirez et al.'s series, 1 - e as v**(1/5), constant
restitution at any speed), two beads colliding free (momentum), the energy
balance E + W = E(0), the compiled kernel bit for bit its NumPy code, and the
refusals of bad input."""

import math

import numpy as np
import pytest

from granchain import InputError, Scene, plan
from granchain.engines.reference import driver
from granchain.model import dissipation

ETA = 5657.0


def bounce(v: float, **damping) -> tuple[float, object]:
    """Restitution of one grain (mass 1) thrown at the floor at ``v``, no gravity;
    the run lasts three Hertz contact times."""
    scene = Scene(grains=1, gravity=0.0, v_impulse=v, probes=4, snapshots=0, engine="reference",
                  **damping)
    contact_time = 3.22 * (1.0 / (ETA ** 2 * v)) ** 0.2
    res = driver.run(plan(scene.replace(duration=3.0 * contact_time)))
    return float(-res.final_velocity[0] / v), res


def test_constant_restitution_at_three_speeds():
    # the law has no scale: one e at every speed (to the step's error, ~1e-4 at the
    # plan's step), as LAMMPS's coeff_restitution with limit_damping gives it
    for e in (0.9, 0.7):
        got = [bounce(v, restitution=e)[0] for v in (1e-3, 1e-1, 10.0)]
        assert np.allclose(got, e, atol=1e-3), (e, got)
        assert max(got) - min(got) < 1e-9         # the same collision, rescaled


def test_viscoelastic_restitution_follows_the_clipped_collision_over_a_factor_10000():
    # the reference against the reduced collision integrated to 1e-12 (scipy), from
    # b = 0.075 to 0.48: agreement to the step's error (measured <= 1.3e-4)
    a = 0.01
    for v in (1e-4, 1e-2, 1.0):
        got, _ = bounce(v, dissipation_time=a)
        _, b = dissipation.ramirez(a, ETA, 1.0, v)
        assert abs(got - dissipation.collision(float(b), 0.5, 1.5)) < 3e-4, v


def test_ramirez_series_holds_at_small_b_and_clipping_raises_e():
    # e = 1 - C1 b + C2 b**2 of the unclipped force (Ramirez et al. 1999): its next
    # term is ~b**3, so at b = 0.01 the collision agrees to ~1e-6; clipping the
    # attraction at the end of the contact raises e by ~b**2 (measured 2.6e-6 at
    # b = 0.01, 4e-5 at 0.03, 7e-4 at 0.1, 8e-3 at 0.3)
    for b in (0.003, 0.01, 0.03):
        series = 1 - dissipation.RAMIREZ_C1 * b + dissipation.RAMIREZ_C2 * b * b
        free = dissipation.collision(b, 0.5, 1.5, clipped=False)
        clipped = dissipation.collision(b, 0.5, 1.5)
        assert abs(free - series) < 2 * b ** 3, b
        assert 0 < clipped - free < 0.1 * b, b


def test_one_minus_e_scales_as_v_to_the_fifth_at_small_b():
    # a factor 1e5 in speed is a factor 10 in b: 1 - e by ~10 at small b (the series'
    # b**2 term makes the ratio 10 (1 - C2/C1 (b2 - b1)) ~ 9.8 here)
    a = 1e-4
    (e1, _), (e2, _) = bounce(1e-5, dissipation_time=a), bounce(1.0, dissipation_time=a)
    slope = math.log((1 - e2) / (1 - e1)) / math.log(1e5)
    assert abs(slope - 0.2) < 0.005, slope


def test_energy_balance_with_the_dissipated_work():
    # E(t) + W(t) = E(0): the guard's check, second order in the step like the
    # undamped scheme's energy error (measured 1.5e-4 at the plan's step, 3.7e-5 at
    # half of it, on this strongly damped chain)
    for damping in (dict(restitution=0.8), dict(dissipation_time=0.02)):
        pl = plan(Scene(grains=40, gravity=0.0, v_impulse=1e-2, engine="reference", **damping))
        res = driver.run(pl)
        assert res.energy_error < 5e-4, damping
        half = plan(pl.scene.replace(timestep=pl.dt / 2, duration=pl.steps * pl.dt))
        assert driver.run(half).energy_error < 0.3 * res.energy_error, damping


def test_two_beads_of_different_materials_conserve_momentum():
    # a damped brass striker on a damped steel chain, no gravity, stopped while the
    # signal is 40 beads deep of 200: the floor's contact carries nothing the sum
    # can see (the last bead has barely moved), so every force is a pair force and
    # the total momentum stays the striker's to rounding (measured 1e-15 relative)
    import dataclasses
    from granchain.model.chain import Chain, Segment, Striker
    from granchain.model.materials import BUILT_IN
    steel = dataclasses.replace(BUILT_IN["steel"], dissipation_time=2e-7)
    brass = dataclasses.replace(BUILT_IN["brass"], dissipation_time=5e-7)
    chain = Chain(segments=(Segment(200, 0.008, steel),), striker=Striker(0.006, brass, 0.5))
    pl = plan(Scene.beads(chain, gravity=0.0, depth=40, snapshots=0, probes=8, engine="reference"))
    assert pl.damping.law == "viscoelastic"
    a = pl.damping.times
    assert a[0] * pl.statics.units.time == pytest.approx(                  # brass on steel
        dissipation.mixed_time(5e-7, brass.compliance, 2e-7, steel.compliance), rel=1e-12)
    assert a[1] * pl.statics.units.time == pytest.approx(2e-7, rel=1e-12)  # steel on steel
    st = pl.statics
    res = driver.run(pl, window=True)
    p0 = st.masses[0] * st.velocity
    moved = res.final_velocity != 0.0
    assert moved[0] and moved[30]
    assert abs(float(np.sum(st.masses * res.final_velocity)) - p0) < 1e-11 * p0
    assert res.energy_error < 1e-3


@pytest.mark.parametrize("damping", [dict(restitution=0.85), dict(dissipation_time=0.005)])
@pytest.mark.parametrize("scheme", ["verlet", "yoshida4"])
def test_compiled_is_the_numpy_code_bit_for_bit(damping, scheme):
    elastic = plan(Scene(grains=30, gravity=1.0, v_impulse=1e-2))
    pl = plan(Scene(grains=30, gravity=1.0, v_impulse=1e-2, engine="reference", timestep=elastic.dt,
                    duration=elastic.steps * elastic.dt / 4, **damping))
    a = driver.run(pl, scheme=scheme, kernel="compiled")
    b = driver.run(pl, scheme=scheme, kernel="numpy")
    assert np.array_equal(a.final_psi, b.final_psi) and np.array_equal(a.final_velocity,
                                                                       b.final_velocity)
    assert np.array_equal(a.trajectory.velocity, b.trajectory.velocity)
    assert a.energy_error == pytest.approx(b.energy_error, rel=1e-9)   # sums in another order


def test_undamped_scenes_have_no_damping_and_keep_their_record():
    s = Scene(grains=100)
    assert plan(s).damping is None and not s.dissipative
    assert "restitution" not in s.inputs() and "dissipation_time" not in s.inputs()
    assert plan(Scene(grains=100, restitution=1.0)).damping is None
    assert plan(Scene(grains=100, dissipation_time=0.0)).damping is None


def test_lammps_takes_a_dissipative_chain_in_its_granular_contact():
    assert plan(Scene(grains=100, restitution=0.9)).pair == "granular"
    assert plan(Scene(grains=100)).pair == "table"
    with pytest.raises(InputError, match=r"p = 1.5 \(") as err:
        plan(Scene(grains=100, p=1.2, dissipation_time=0.01))
    assert err.value.option == "engine"


def test_gear3_refuses_a_velocity_dependent_force():
    pl = plan(Scene(grains=20, gravity=0.0, v_impulse=1e-2, restitution=0.9, engine="reference"))
    with pytest.raises(ValueError, match="gear3"):
        driver.run(pl, scheme="gear3")


@pytest.mark.parametrize("field, value, words", [
    ("dissipation_time", -1.0, "dissipation time >= 0"),
    ("restitution", 0.0, "0 < e <= 1"),
    ("restitution", 1.2, "0 < e <= 1"),
    ("restitution", float("nan"), "finite"),
])
def test_bad_damping_is_refused_naming_the_field(field, value, words):
    with pytest.raises(InputError, match=words) as err:
        Scene(**{field: value})
    assert field in str(err.value)


def test_both_laws_at_once_are_refused():
    with pytest.raises(InputError, match="not both"):
        Scene(restitution=0.9, dissipation_time=0.1)


def test_the_mixed_contact_takes_the_compliance_weighted_time():
    assert dissipation.mixed_time(2.0, 1.0, 2.0, 3.0) == 2.0      # equal materials
    assert dissipation.mixed_time(2.0, 1.0, 5.0, 0.0) == 2.0      # a rigid flat: the bead's
    assert dissipation.mixed_time(1.0, 1.0, 4.0, 3.0) == pytest.approx(3.25)


def test_lammps_coeff_restitution_maps_back_onto_gamma():
    gamma = dissipation.restitution_gamma(0.9, 1.5)
    e_lammps = dissipation.lammps_coeff_restitution(gamma)
    log = math.log(e_lammps)
    assert math.sqrt(5) * -log / math.sqrt(math.pi ** 2 + log ** 2) == pytest.approx(gamma, rel=1e-12)
    # LAMMPS's unclipped law gives about its own e; clipping raises it to the target
    assert dissipation.collision(gamma, 0.25, 1.5, clipped=False) == pytest.approx(e_lammps, abs=2e-4)
    assert dissipation.collision(gamma, 0.25, 1.5) == pytest.approx(0.9, abs=1e-9)


@pytest.mark.parametrize("args, words", [
    (["--restitution", "1.5"], "--restitution: got 1.5; expected a restitution e with 0 < e <= 1"),
    (["--dissipation-time", "-0.1"], "--dissipation-time: got -0.1; expected a dissipation time >= 0"),
    (["--restitution", "0.9", "--dissipation-time", "0.1"], "not both"),
    (["--material", "steel", "--diameter", "8 mm", "--grains", "10", "--dissipation-time", "0.5"],
     "a physical scene needs a unit here, e.g. '0.5 us'"),
])
def test_the_command_line_refuses_bad_damping_on_one_line(granchain_cli, tmp_path, args, words):
    res = granchain_cli("run", *args, "--engine", "reference", "--out", tmp_path / "r")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], res.stderr
    assert not (tmp_path / "r").exists()
