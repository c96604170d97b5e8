"""Real beads against closed forms: Hertz's contact constant, two spheres'
collision, the paper's program units, a user's materials."""

import math

import numpy as np
import pytest

import granchain
from granchain.engines import reference
from granchain.model import theory
from granchain.model.chain import hertz_eta, sphere_mass
from granchain.model.materials import BUILT_IN
from granchain.model.units import PROGRAM

from closed_forms import hertz


STEEL, BRASS, WC = BUILT_IN["steel"], BUILT_IN["brass"], BUILT_IN["tungsten carbide"]


def test_the_contact_constant_is_hertz_for_identical_and_mixed_spheres():
    r = 4e-3
    # identical spheres: eta = (2/3) E / (1 - nu**2) sqrt(R / 2)
    assert hertz_eta(r, STEEL, r, STEEL) == pytest.approx(
        2.0 / 3.0 * STEEL.young_modulus / (1 - STEEL.poisson ** 2) * math.sqrt(r / 2), rel=1e-14)
    # a sphere on a rigid flat: R* = R, the flat's compliance 0
    assert hertz_eta(r, BRASS, None, None) == pytest.approx(
        4.0 / 3.0 * BRASS.young_modulus / (1 - BRASS.poisson ** 2) * math.sqrt(r), rel=1e-14)
    # eta = (5/2) b with b = (2 / (5 D)) sqrt(R*), D = (3/4)(c1 + c2) (Eqs. 2-3)
    d = 0.75 * (WC.compliance + BRASS.compliance)
    b = 2.0 / (5.0 * d) * math.sqrt(r * 3e-3 / (r + 3e-3))
    assert hertz_eta(r, WC, 3e-3, BRASS) == pytest.approx(2.5 * b, rel=1e-14)


def test_two_spheres_collide_as_hertz_says():
    """Tungsten carbide (10 mm) on brass (6 mm) at 0.4 m/s, free: the in-house
    integrator against the closed forms. Velocity Verlet's error is (omega dt)**2:
    at t_c / 4000 steps, ~1e-6 relative."""
    ra, rb, v = 5e-3, 3e-3, 0.4
    ma, mb = sphere_mass(2 * ra, WC), sphere_mass(2 * rb, BRASS)
    eta = hertz_eta(ra, WC, rb, BRASS)
    delta_max, t_c = hertz(ma, ra, WC, mb, rb, BRASS, v)
    accel = reference.chain_acceleration(np.array([0.0]), eta, 1.5, np.array([ma, mb]), floor=False)
    dt = t_c / 4000
    psi, vel = np.zeros((1, 2)), np.array([[v, 0.0]])
    a = accel(psi, np.empty_like(psi))
    deepest, t, prev = 0.0, 0.0, 0.0
    while True:
        reference.step_verlet(psi, vel, a, accel, dt)
        t += dt
        overlap = psi[0, 0] - psi[0, 1]
        deepest = max(deepest, overlap)
        if overlap < 0.0 < prev:
            end = t - dt * overlap / (overlap - prev)       # the zero crossing, linear
            break
        prev = overlap
    assert deepest == pytest.approx(delta_max, rel=1e-5)
    assert end == pytest.approx(t_c, rel=1e-4)
    # elastic: restitution 1, and the point-mass velocities after the collision
    va, vb = vel[0]
    assert (vb - va) / v == pytest.approx(1.0, abs=1e-6)
    assert va == pytest.approx((ma - mb) / (ma + mb) * v, rel=1e-5)
    assert vb == pytest.approx(2 * ma / (ma + mb) * v, rel=1e-5)


def test_what_the_papers_program_units_describe():
    """docs/materials.md: the paper's bead is 1 mm across, 2.36e-5 kg (a density of
    4.5e4 kg/m^3), with eta = 4.14e7 N/m^1.5: as identical Hertz spheres, E/(1 - nu^2)
    = 3.9 GPa."""
    u = PROGRAM
    eta_si = 5657.0 * u.scale_p(1.5)
    assert eta_si == pytest.approx(4.14e7, rel=1e-3)
    assert 100 * u.length == pytest.approx(1e-3)
    rho = u.mass / (math.pi / 6 * (1e-3) ** 3)
    assert rho == pytest.approx(4.51e4, rel=1e-3)
    e_reduced = eta_si * 1.5 / math.sqrt(0.5e-3 / 2)      # eta = (2/3) E/(1-nu^2) sqrt(R/2)
    assert e_reduced == pytest.approx(3.93e9, rel=1e-2)
    assert u.acceleration == pytest.approx(9.799, rel=1e-4)
    assert theory.weak_exponents(1.5)["velocity"] == -0.25
    assert granchain.Scene().units == "program"


def test_a_users_material_wins_over_an_alias(tmp_path):
    """A materials.toml entry named like an alias (glass) is the one looked up."""
    from granchain.inputs.materials import load
    from granchain.model import materials
    (tmp_path / "m.toml").write_text('[glass]\nyoung_modulus = "62 GPa"\npoisson = 0.2\n'
                                     'density = "2.2 g/cm^3"\n')
    table = load(tmp_path / "m.toml")
    assert materials.lookup("glass", table).young_modulus == 62e9
    assert materials.lookup("Soda-Lime Glass", table).young_modulus == 69e9
    assert materials.lookup("aluminum", table).name == "aluminium"
