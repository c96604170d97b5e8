"""Engines behind one interface (registry): the LAMMPS deck and session, the in-house integrator, dumps and guards."""
