"""granchain: waves in a vertical granular chain under gravity, in LAMMPS,
checked against an in-house integrator (Phys. Rev. E 63, 061310).

The library in four calls::

    import granchain
    scene = granchain.Scene(grains=300, v_impulse=0.01)   # inputs only, checked field by field
    plan = granchain.plan(scene)                           # what a run does: pure, no I/O
    record = granchain.run(scene, out="runs/demo")         # the run, published whole
    record.status, record.exponents["velocity"]["exponent"], record.probes["velocity"]

``run`` never changes matplotlib's backend, the working directory or the
environment, and starts no process, so it is safe in a notebook or a thread;
LAMMPS runs in a worker thread of its own, stopped if the run is interrupted.
The command line (``granchain --help``) is a thin layer over it.
"""

from .errors import EngineError, InputError, StabilityError
from .model.plan import Plan, plan
from .model.scene import Scene
from .record import RunRecord
from .version import __version__


def run(scene: Scene, out="granchain-run", progress=None,
        accept_precision: float | None = None) -> RunRecord:
    """Run ``scene`` end to end into the folder ``out`` and return its record
    (``status``, exponents, cross-check, timings, and the probe arrays in
    ``probes``). A failed run is a record too (its status says how it failed);
    bad input raises InputError before anything runs, and so does a LAMMPS
    run whose cross-check could not resolve its tolerance (LAMMPS's rounding
    on a long chain or under a weak impulse), unless ``accept_precision`` is at
    least the precision predicted: the run then reports its cross-check as
    ``unresolved``. ``progress``: a callable taking one line of text, or None."""
    from .jobs import run as one_run
    return one_run.run(one_run.prepare(scene, accept_precision), out,
                       progress=progress or (lambda msg: None))


__all__ = ["Scene", "Plan", "plan", "run", "RunRecord", "InputError", "EngineError",
           "StabilityError", "__version__"]
