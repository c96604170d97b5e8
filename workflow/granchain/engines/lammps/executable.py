"""The wheel's ``lmp`` executable, under the mpich wheel's ``mpiexec`` for more
than one rank: a run in its own processes, in the deck's folder (``cwd`` of
the child, never of this process)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from . import mpi
from ...errors import EngineError


def _executable(name: str) -> Path:
    path = Path(sys.executable).parent / name
    if not path.exists():
        raise EngineError(f"cannot find {name} beside {sys.executable}; install the package "
                          "with its dependencies (lammps[mpi])")
    return path


def run_lmp(folder: Path, input_name: str, ranks: int = 1,
            log_name: str = "log.lammps") -> float:
    """Run the deck with the wheel's ``lmp`` executable, under the mpich wheel's
    ``mpiexec -n ranks`` when ranks > 1 (LAMMPS splits the chain along z into
    that many domains). Returns the wall time in seconds."""
    cmd = [str(_executable("lmp")), "-nocite", "-in", input_name, "-log", log_name,
           "-screen", "none"]
    if ranks > 1:
        cmd = [str(_executable("mpiexec")), "-n", str(int(ranks)), *cmd]
    env = dict(os.environ)
    libs = [str(p.parent) for p in [mpi.library()] if p is not None]
    env["LD_LIBRARY_PATH"] = os.pathsep.join(filter(None, [*libs, env.get("LD_LIBRARY_PATH")]))
    t0 = time.perf_counter()
    res = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        log = Path(folder) / log_name
        text = log.read_text(errors="replace") if log.exists() else res.stderr
        errors = [line for line in text.splitlines() if line.startswith("ERROR")]
        raise EngineError(f"lmp ({ranks} rank{'s' * (ranks > 1)}) failed: "
                          f"{errors[0] if errors else res.stderr.strip()[-300:]}")
    return wall
