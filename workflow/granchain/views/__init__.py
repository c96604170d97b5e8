"""What people look at and share: space-time maps, animations and trajectories
that viewers (OVITO, VMD, ASE) open, made from a run folder's own files.

By role: ``frames`` (a run's whole-chain frames: its trajectory or its
snapshots), ``spacetime`` (velocity over depth and time), ``animation`` (GIF,
MP4) and ``export`` (extended XYZ, LAMMPS dump, netCDF).
"""

from .animation import animate
from .frames import Frames, load

__all__ = ["Frames", "animate", "load"]
