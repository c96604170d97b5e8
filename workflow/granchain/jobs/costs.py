"""What a scene is predicted to cost, in seconds of one core: the task
runner's priorities (costliest first), its batches of small scenes and its
ETA all read it; and the memory it needs, which a batch job's worker must have.

A scene's cost is a fixed part (planning, the analysis of its probes, its
files) and its engines' work in atom-steps at their throughputs. The figures
are this machine's, measured on the canonical scenes (docs/speed.md); an
estimate off by a factor still orders scenes and sizes batches well.
"""

from __future__ import annotations

from ..model import window

RATE_REFERENCE = 5e8        # atom-steps per second of the compiled reference
RATE_NUMPY = 1.1e8          # of the reference in NumPy
RATE_LAMMPS = 3.3e7         # of LAMMPS, pair table, one core
SCENE_S = 0.05              # a reference-only scene's fixed part (30 beads: 50 ms)
LAMMPS_SCENE_S = 0.3        # what LAMMPS adds to it: its start, the deck, reading its dumps


def atom_steps(plan) -> dict:
    """A scene's work in atom-steps: the windowed reference's alone, or, for a
    LAMMPS scene, LAMMPS's and the reference's on the deck's window blocks."""
    if plan.scene.engine == "lammps":
        both = window.atom_steps(window.blocks(plan))
        return {"reference": both, "lammps": both}
    return {"reference": window.atom_steps(window.blocks(plan, window.REFERENCE_EVERY)),
            "lammps": 0}


def seconds(plan, rate: float = RATE_REFERENCE) -> float:
    """The predicted seconds of one core for the scene of ``plan`` (``rate``:
    the reference's throughput)."""
    work = atom_steps(plan)
    fixed = SCENE_S + (LAMMPS_SCENE_S if work["lammps"] else 0.0)
    return fixed + work["reference"] / rate + work["lammps"] / RATE_LAMMPS


BASE_MB = 180.0             # a worker's own: Python, NumPy, numba's kernels, the engines
FRAME_COPIES = 2.0          # a trajectory's frames are held twice as they are written (measured)


def megabytes(plan) -> float:
    """The predicted peak memory of a worker running the scene of ``plan``, in MB
    (1e6 bytes): its own, the chain's state, the probes' series (velocity,
    displacement, force, the sensors' neighbours), the whole-chain snapshots and,
    twice over, the trajectory's frames (velocity and displacement, float64).
    Measured on 1e5 grains, reference alone: 226 MB with 32 snapshots, 528 MB
    with 100 frames besides."""
    n = plan.statics.grains
    sc = plan.schedule
    whole = (len(sc.snapshot_steps) + FRAME_COPIES * len(sc.frame_steps)) * n * 16
    samples = plan.steps // plan.budget.sample_every + 1
    probes = samples * len(sc.probe_grains) * 8 * 6
    return BASE_MB + (whole + probes + n * 8 * 40) / 1e6
