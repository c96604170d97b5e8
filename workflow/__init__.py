"""granchain: waves in a vertical granular chain under gravity, in LAMMPS,
checked against an in-house integrator (Phys. Rev. E 63, 061310)."""

__version__ = "0.1.0"
