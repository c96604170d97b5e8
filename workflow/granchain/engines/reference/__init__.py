"""The in-house integrator: Eq. 1 in displacement-from-equilibrium form (Eq. 6).

With ``psi_n`` the displacement of grain n from equilibrium and
``delta_n = delta0_n + psi_n - psi_{n+1}`` the overlap of contact n
(``psi_{N+1} = 0``: the floor), Eq. 1 becomes

    m psi_n'' = e_{n-1} - e_n,   e_n = F(delta_n) - F(delta0_n),   e_0 = 0,

because the static forces balance gravity exactly (Eq. 4). Working with psi
keeps the weak signal (~1e-5 of a grain) at full precision, where absolute
coordinates of ~1e5 would round it. The scheme is velocity Verlet, step for
step what LAMMPS' ``fix nve`` does, so a difference between the two is the
contact table and LAMMPS' rounding, never the method.

The start is the deck's own: grains sit where the data file puts them (the
equilibrium rounded to doubles), and grain 1 moves down at ``v_impulse``.

Other schemes, for the work-precision benchmark (``SCHEMES``): ``yoshida4``,
the fourth-order symplectic triple jump (three Verlet substeps, weights
``w1, w0, w1``); ``gear3``, the paper's third-order Gear predictor-corrector
(four Nordsieck values x, v dt, a dt^2/2, b dt^3/6; corrector 1/6, 5/6, 1, 1/3).

Savings: ``window`` (``model.window``) integrates only the grains the
signal can have reached (the rest sit at the deck's equilibrium); ``run_batch``
integrates many scenes of one chain as rows of one array; and the steps between
two observations run in one call of a compiled kernel (``kernels``, the same
arithmetic as the NumPy code of ``spec``, which stays the readable specification).

By part: ``spec`` (the force and the schemes in NumPy), ``kernels`` (the same,
compiled by numba), ``driver`` (a run's state, its stepping loop, its records),
``engine`` (the engine the registry names: runs and trials).
"""

from .driver import (KERNELS, ReferenceResult, State, default_kernel, integrate, run, run_batch,
                     start)
from .spec import (SCHEMES, Gear3, acceleration_function, chain_acceleration, contact_excess,
                   initial_displacement, initial_jerk, initial_state, step_verlet, step_yoshida4)

__all__ = ["KERNELS", "ReferenceResult", "State", "default_kernel", "integrate", "run",
           "run_batch", "start", "SCHEMES", "Gear3", "acceleration_function",
           "chain_acceleration", "contact_excess", "initial_displacement", "initial_jerk",
           "initial_state", "step_verlet", "step_yoshida4"]
