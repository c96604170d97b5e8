"""What an engine run leaves behind: probe time series and whole-chain snapshots.

All arrays are float64, positive downward, in the scene's units.
``velocity`` and ``displacement`` are (T, P): sample time by probe; the
displacement is from equilibrium (psi of Eq. 5). Snapshots are (S, N) grain
velocities of the whole chain at ``snapshot_time``.
"""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class Trajectory:
    time: np.ndarray              # (T,)
    grain: np.ndarray             # (P,) 1-based from the top
    velocity: np.ndarray          # (T, P)
    displacement: np.ndarray      # (T, P)
    snapshot_time: np.ndarray     # (S,)
    snapshot_velocity: np.ndarray  # (S, N)

    def __post_init__(self):
        t, p = len(self.time), len(self.grain)
        for name in ("velocity", "displacement"):
            shape = getattr(self, name).shape
            if shape != (t, p):
                raise ValueError(f"{name} has shape {shape}, expected {(t, p)}")
        if self.snapshot_velocity.shape[0] != len(self.snapshot_time):
            raise ValueError("snapshot_velocity and snapshot_time disagree in length")

    def probes_npz(self) -> dict:
        """The arrays of ``probes.npz``."""
        return {"time": self.time, "grain": self.grain, "velocity": self.velocity,
                "displacement": self.displacement}

    def snapshots_npz(self) -> dict:
        """The arrays of ``snapshots.npz``: ``time`` (S,), ``velocity`` (S, N) of
        grains 1..N."""
        return {"time": self.snapshot_time, "velocity": self.snapshot_velocity}
