"""How the damping of ``model.dissipation`` maps onto LAMMPS's granular models.

Both laws use LAMMPS's ``hertz`` normal model (``F = k_n sqrt(R_eff) delta**(3/2)``,
``k_n = eta / sqrt(R_eff)``) with ``limit_damping``, which clips the total normal
force at zero as the reference does:

- viscoelastic: ``damping viscoelastic``, ``eta_n m_eff a delta'`` with ``a =
  sqrt(R_eff delta)``, is ``eta A (3/2) delta**(1/2) delta'`` when
  ``eta_n0 = (3/2) k_n A / m_eff``;
- restitution: ``damping coeff_restitution``, ``sqrt(5) beta(e') sqrt(m_eff F / delta)``,
  is ``gamma sqrt(m_eff eta) delta**(1/4)`` when ``sqrt(5) beta(e') = gamma``
  (``dissipation.lammps_coeff_restitution``).
"""

from __future__ import annotations

from ...model.dissipation import lammps_coeff_restitution

DAMPING_MODEL = {"viscoelastic": "viscoelastic", "restitution": "coeff_restitution"}
FLOOR_MASS_FACTOR = 1e20   # the compact deck's floor atom: m_eff of its contact is the grain's, exactly


def damping_coefficient(plan, kn: float, m_eff: float, a: float) -> float:
    """The normal model's second coefficient: ``eta_n0`` of ``damping viscoelastic``
    (its ``eta_n0 m_eff sqrt(R delta)`` is our ``eta A (3/2) delta**(1/2)`` when
    ``eta_n0 = (3/2) k_n A / m_eff``), or the ``e`` of ``coeff_restitution`` whose
    ``sqrt(5) beta(e)`` is our gamma."""
    dm = plan.damping
    if dm.law == "viscoelastic":
        return 1.5 * kn * a / m_eff
    return lammps_coeff_restitution(dm.gamma)
