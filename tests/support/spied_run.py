"""A run that keeps what the cross-check compared (shared by the edge-case tests)."""

import pytest

from granchain.analysis import crosscheck
from granchain.jobs import run as job
from granchain.model.plan import Plan
from granchain.model.scene import Scene


def run(scene: Scene | Plan | job.Prepared, out, accept_precision=None):
    """``jobs.run.run``; returns (record, LAMMPS trajectory, reference
    trajectory), the two as the cross-check compared them (at the plan's
    rounding floor, ``precision.rounding_floor``, which the run passes)."""
    prepared = scene if isinstance(scene, job.Prepared) else job.prepare(scene, accept_precision)
    seen = {}
    original = crosscheck.compare

    def compare(lammps, ref, *args, **kwargs):
        seen["lammps"], seen["ref"] = lammps, ref
        return original(lammps, ref, *args, **kwargs)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(crosscheck, "compare", compare)
        rec = job.run(prepared, out)
    return rec, seen["lammps"], seen["ref"]
