"""This machine's throughputs, measured: what ``costs`` predicts a scene's seconds with.

Each engine path's rate, in atom-steps per second of one core, is timed on a
short run the first time a process needs it, and kept in the user's cache
(``$XDG_CACHE_HOME/granchain/rates.json``, or ``~/.cache/...``) for the machine it
was measured on (its host, CPU model and core count, and the versions of
granchain, numba and LAMMPS's wheel): later processes read it. The paths:

- ``reference``: the compiled kernels (numba), where numba is importable;
- ``numpy``: the reference's NumPy specification, where it is not (4 to 5 times slower);
- ``lammps``: LAMMPS's pair table on one core, from the loop time LAMMPS itself
  reports for a short deck run by the wheel's ``lmp`` (its start-up left out).

``GRANCHAIN_RATES`` set to a JSON file uses its rates instead (a machine one
cannot time, or a test that must not). A cache that does not read is measured
again; nothing else is written.
"""

from __future__ import annotations

import functools
import json
import os
import platform
import re
import tempfile
import time
from pathlib import Path

PATHS = ("reference", "numpy", "lammps")
CACHE = "rates.json"
TIMING_GRAINS = 2000       # a chain long enough that a step is the kernel's, not the call's
TIMING_S = 0.3             # about this long per path (a LAMMPS start comes on top)
_LOOP = re.compile(r"Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms")


def cache_file() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "granchain" / CACHE


def machine() -> dict:
    """What a measurement holds for: the host, its CPU, its cores, the versions."""
    from importlib import metadata
    cpu = ""
    try:
        cpu = next((line.split(":", 1)[1].strip() for line in
                    Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("model name")), "")
    except OSError:
        pass

    def version(name):
        try:
            return metadata.version(name)
        except metadata.PackageNotFoundError:
            return None
    from ..version import __version__
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(),
            "granchain": __version__, "numba": version("numba"), "lammps": version("lammps")}


def _read(path: Path) -> dict:
    try:
        doc = json.loads(path.read_text())
        return doc if isinstance(doc, dict) else {}
    except (OSError, ValueError):
        return {}


def rate(path: str) -> float:
    """Atom-steps per second of one core on ``path`` (``PATHS``), measured once on
    this machine and cached (see the module); ``GRANCHAIN_RATES``, as it is at the
    call, names a file of given rates instead."""
    return _rate(path, os.environ.get("GRANCHAIN_RATES") or None)


@functools.lru_cache(maxsize=None)
def _rate(path: str, given: str | None) -> float:   # rate's, cached by what it reads
    if path not in PATHS:
        raise ValueError(f"path must be one of {', '.join(PATHS)}")
    if given:
        return float(_read(Path(given))["rates"][path])
    file = cache_file()
    doc = _read(file)
    here = machine()
    if doc.get("machine") != here:
        doc = {"machine": here, "rates": {}}
    found = (doc.get("rates") or {}).get(path)
    if isinstance(found, (int, float)) and found > 0:
        return float(found)
    measured = MEASURE[path]()
    doc["rates"][path] = measured
    doc.setdefault("measured", {})[path] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
    _write(file, doc)
    return measured


rate.cache_clear = _rate.cache_clear   # forget every measured and given rate


def _write(file: Path, doc: dict) -> None:
    """The cache, whole (another process measuring meanwhile writes its own whole)."""
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile("w", dir=file.parent, delete=False, suffix=".tmp") as f:
            json.dump(doc, f, indent=1)
        os.replace(f.name, file)
    except OSError:
        pass                                # no cache: the next process measures again


def _reference(kernel: str) -> float:
    from ..engines import registry
    from ..model.plan import plan as make_plan
    from ..model.scene import Scene
    pl = make_plan(Scene(grains=TIMING_GRAINS, v_impulse=1e-3, engine="reference", window=False,
                         duration=5.0, snapshots=0))
    state = registry.reference().state(pl, kernel)
    state.advance(8)                            # compiled or loaded: not timed
    steps, spent = 16, 0.0
    while spent < TIMING_S:
        steps *= 2
        t0 = time.perf_counter()
        state.advance(steps)
        spent = time.perf_counter() - t0
    return steps * pl.grains / spent


def _lammps() -> float:
    from ..engines import registry
    from ..engines.lammps.names import LOG
    from ..model.plan import plan as make_plan
    from ..model.scene import Scene
    pl = make_plan(Scene(grains=TIMING_GRAINS, v_impulse=1e-3, window=False, duration=3.0,
                         snapshots=0, forces=False, probes=4))
    with tempfile.TemporaryDirectory() as tmp:
        registry.lammps(1).run(pl, Path(tmp) / "deck")      # the lmp executable, one rank
        loops = _LOOP.findall((Path(tmp) / "deck" / LOG).read_text())
    seconds = sum(float(t) for t, _, _ in loops)
    work = sum(int(s) * int(n) for _, s, n in loops)
    return work / seconds


MEASURE = {"reference": lambda: _reference("compiled"), "numpy": lambda: _reference("numpy"),
           "lammps": _lammps}


def reference_path() -> str:
    """The reference's path on this machine: compiled where numba is importable."""
    from ..engines.reference import kernels
    return "reference" if kernels.available else "numpy"
