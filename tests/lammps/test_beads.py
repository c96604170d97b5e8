"""Chains of real beads against closed forms, and the three engines against each other.

Hertz's law between spheres of radii R1, R2 and materials (E1, nu1), (E2, nu2):
F = eta delta**(3/2), eta = (4/3) E* sqrt(R*), 1/E* = (1 - nu1**2)/E1 + (1 - nu2**2)/E2,
R* = R1 R2 / (R1 + R2) (Eqs. 2-3; a flat has R* = R). A head-on collision at
approach speed v with reduced mass m* reaches delta_max = (15 m* v**2 / (16 E*
sqrt(R*)))**(2/5) and lasts t_c = 2 (delta_max / v) I, I = int_0^1 (1 -
x**(5/2))**(-1/2) dx = Gamma(7/5) Gamma(1/2) / Gamma(9/10) = 1.4716; elastic, so
the velocities after are those of an elastic collision of point masses."""

import math

import numpy as np
import pytest

from granchain import Scene, inputs, plan
from granchain.engines.lammps import granular
from granchain.jobs import run as pipeline
from granchain.model.chain import Chain, Segment, hertz_eta, sphere_mass
from granchain.model.materials import BUILT_IN
from granchain.model.units import PROGRAM

from closed_forms import hertz

SCENES = __import__("pathlib").Path(__file__).resolve().parents[2] / "docs" / "scenes"


STEEL, BRASS, WC = BUILT_IN["steel"], BUILT_IN["brass"], BUILT_IN["tungsten carbide"]


@pytest.mark.parametrize("pair", ["table", "granular"])
def test_a_bead_bounces_off_a_brass_floor_as_hertz_says(tmp_path, pair):
    """A steel bead (8 mm) thrown at 0.5 m/s onto a brass flat, no gravity, in
    LAMMPS: the contact (force > 0 at the probe) lasts t_c within one sample, and
    the bead leaves at -0.5 m/s."""
    chain = Chain(segments=(Segment(count=1, diameter=8e-3, material=STEEL),), floor=BRASS)
    m = sphere_mass(8e-3, STEEL)
    _, t_c = hertz(m, 4e-3, STEEL, None, None, BRASS, 0.5)
    scene = Scene.beads(chain, gravity=0.0, v_impulse=0.5, duration=3 * t_c, pair=pair)
    rec = pipeline.run(scene, tmp_path / "bounce")
    assert rec.ok, rec.message
    assert rec.crosscheck["status"] == "passed" and rec.crosscheck["max_rel_velocity_diff"] > 0
    t, force, vz = (rec.probes[k] for k in ("time", "force", "velocity"))
    touching = t[force[:, 0] > 0]
    step = t[1] - t[0]
    assert abs(touching[-1] - t_c) <= step                     # the last sample in contact
    # elastic, to Verlet's energy error frozen in when the contact opens, (omega dt)**2
    # of the impulse's energy with omega = pi / t_c (1.2e-6 measured)
    bound = (math.pi / t_c * plan(scene).dt * plan(scene).statics.units.time) ** 2
    assert vz[-1, 0] == pytest.approx(-0.5, rel=bound)
    assert rec.files["scene"].endswith("scene.json")


def test_the_horizontal_steel_chain_carries_nesterenkos_solitary_wave(tmp_path):
    """Steel beads (8 mm) struck at 0.2 m/s, no gravity: the leading pulse settles
    to a solitary wave of peak velocity v_m ~ 0.68 v, whose speed is a little
    below Nesterenko's long-wave V_s = c0**(4/5) v_m**(1/5), c0 = sqrt(8E / (5 pi
    rho (1 - nu**2))): the discrete chain's deviation is measured, 0.992."""
    chain = Chain(segments=(Segment(count=200, diameter=8e-3, material=STEEL),))
    rec = pipeline.run(Scene.beads(chain, gravity=0.0, v_impulse=0.2), tmp_path / "sw")
    assert rec.ok, rec.message
    peaks = np.genfromtxt(rec.out / "peaks.csv", delimiter=",", names=True)
    deep = (peaks["depth"] >= 40) & np.isfinite(peaks["v_peak"])
    v_m = peaks["v_peak"][deep]
    assert np.ptp(v_m) / v_m.mean() < 1e-4                   # settled: a solitary wave
    assert v_m.mean() / 0.2 == pytest.approx(0.6816, abs=0.001)
    c0 = math.sqrt(8 * STEEL.young_modulus / (5 * math.pi * STEEL.density * (1 - STEEL.poisson ** 2)))
    nesterenko = c0 ** 0.8 * v_m.mean() ** 0.2
    h, tp = peaks["depth"][deep], peaks["t_peak"][deep]
    speed = np.polyfit(tp, h, 1)[0] * 8e-3                    # m/s: grains per second times D
    assert 0.985 < speed / nesterenko < 0.999, speed / nesterenko


def test_a_precompressed_chain_carries_sound_at_the_linearised_speed(tmp_path):
    """Steel beads (8 mm) squeezed by 20 N, no gravity, a weak impulse (1e-4 m/s):
    the front travels at the long-wave speed c = d sqrt(k / m), k = (3/2) eta
    delta0**(1/2) the contact's stiffness at the static overlap. The half-height
    arrival trails the true front by ~h**(1/3) grains, so the speed between
    depths 250 and 420 is within 1 % of c, closer to it than between 100 and 250."""
    f0, d = 20.0, 8e-3
    chain = Chain(segments=(Segment(count=500, diameter=d, material=STEEL),))
    rec = pipeline.run(Scene.beads(chain, gravity=0.0, v_impulse=1e-4, precompression=f0,
                                         depth=420), tmp_path / "sound")
    assert rec.ok, rec.message
    eta, m = hertz_eta(d / 2, STEEL, d / 2, STEEL), sphere_mass(d, STEEL)
    delta0 = (f0 / eta) ** (2 / 3)
    c = d * math.sqrt(1.5 * eta * math.sqrt(delta0) / m)
    peaks = np.genfromtxt(rec.out / "peaks.csv", delimiter=",", names=True)
    h, t = peaks["depth"], peaks["t_arrival"]
    ok = np.isfinite(t)

    def speed(lo, hi):
        sel = ok & (h >= lo) & (h <= hi)
        return np.polyfit(t[sel], h[sel], 1)[0] * d

    mid, deep = speed(100, 250), speed(250, 420)
    assert abs(deep / c - 1) < 0.01 and abs(deep / c - 1) < abs(mid / c - 1), (mid / c, deep / c)
    # the static state is the precompression: a sensor bead reads f0 before the signal comes
    assert rec.probes["force"][0, -1] == pytest.approx(f0, rel=1e-9)


@pytest.mark.parametrize("pair", ["table", "granular"])
def test_the_mixed_chain_agrees_in_every_engine(tmp_path, pair):
    """Dimer (steel 8 mm, brass 6 mm) with a steel striker, precompression and a
    brass floor (docs/scenes/mixed.toml): LAMMPS's table deck, LAMMPS's own
    granular Hertz contact and the reference agree within the error budget's
    engine share (3.5e-5)."""
    scene = inputs.load_file(SCENES / "mixed.toml", overrides={"pair": pair})
    rec = pipeline.run(scene, tmp_path / pair)
    assert rec.ok, rec.message
    cc = rec.crosscheck
    assert cc["status"] == "passed" and cc["tolerance"] == pytest.approx(3.5e-5)
    assert 0 < cc["max_rel_velocity_diff"] <= 3.5e-5             # LAMMPS's own numbers, compared
    assert rec.probes["grain"][0] == 0                           # the striker is grain 0


def test_a_granular_deck_with_a_wrong_modulus_fails_its_crosscheck(tmp_path, monkeypatch):
    """The check can fail: the granular deck written with the floor's wall 1 %
    too stiff puts LAMMPS beyond the tolerance."""
    real = granular.input_text

    def stiffer(plan, lay, folder=None):
        text = real(plan, lay, folder)
        line = next(ln for ln in text.splitlines() if "wall/gran" in ln)
        e_wall = line.split()[6]
        return text.replace(line, line.replace(e_wall, repr(float(e_wall) * 1.01)))

    monkeypatch.setattr(granular, "input_text", stiffer)
    chain = Chain(segments=(Segment(count=20, diameter=8e-3, material=STEEL),), floor=BRASS)
    rec = pipeline.run(Scene.beads(chain, v_impulse=0.1, pair="granular"), tmp_path / "w")
    assert rec.status == "crosscheck_failed" and rec.crosscheck["max_rel_velocity_diff"] > 3.5e-5


def test_the_papers_chain_in_si_gives_the_same_exponents(tmp_path):
    """The paper's program-unit scene written in SI (its bead: 1 mm, 2.36e-5 kg,
    eta = 4.14e7 N/m^1.5, g = 9.80 m/s^2) plans to the same numbers and gives
    the same exponents to 1e-9 (its outputs in SI, the exponents of depth)."""
    u = PROGRAM
    prog = Scene(grains=400, v_impulse=1e-3)
    si = Scene(units="si", grains=400, mass=u.mass, diameter=100 * u.length,
               eta=5657.0 * u.scale_p(1.5), gravity=u.acceleration, v_impulse=1e-3 * u.velocity)
    assert plan(si).steps == plan(prog).steps and plan(si).dt == pytest.approx(plan(prog).dt, rel=1e-12)
    a = pipeline.run(prog, tmp_path / "prog")
    b = pipeline.run(si, tmp_path / "si")
    assert a.ok and b.ok
    for q, fa in a.exponents.items():
        assert b.exponents[q]["exponent"] == pytest.approx(fa["exponent"], abs=1e-9), q
    # outputs in SI: time in s, velocity in m/s
    assert b.probes["time"][-1] == pytest.approx(a.probes["time"][-1] * u.time, rel=1e-12)
    assert b.probes["velocity"].max() == pytest.approx(a.probes["velocity"].max() * u.velocity,
                                                       rel=1e-9)


@pytest.mark.parametrize("name", ["steel", "dimer", "tapered", "impurity", "striker"])
def test_every_example_scene_file_runs_and_crosschecks(tmp_path, name):
    rec = pipeline.run(inputs.load_file(SCENES / f"{name}.toml"), tmp_path / name)
    assert rec.ok and rec.crosscheck["status"] == "passed", rec.message
    assert rec.crosscheck["max_rel_velocity_diff"] <= 3.5e-5
