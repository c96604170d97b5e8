"""Read LAMMPS dumps back through MDAnalysis, at full precision.

MDAnalysis stores positions and velocities as float32, which would round a
signal of ~1e-5 on coordinates of ~1e5 to nothing. So the columns that matter
(``vz``, ``c_disp[3]``) are read as ``additional_columns``, which stay float64;
the deck writes them with 17 significant digits. Frames are checked for their
atom count and atom ids, sorted by atom id, and every value must be finite: a
dump that is empty, truncated or garbled raises :class:`EngineError` naming the
file, and one holding NaN or inf (LAMMPS writes them only once the dynamics has
blown up) raises :class:`StabilityError`.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from . import deck, guard
from .errors import EngineError, StabilityError
from .trajectory import Trajectory

VELOCITY = "vz"
DISPLACEMENT = "c_disp[3]"
ID = "id"


def _why(exc: BaseException) -> str:
    """An exception's text on one short line."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def _universe(path: Path, columns: list[str]):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")   # "guessed all masses to 1.0": masses are not read
        import MDAnalysis as mda
        try:
            return mda.Universe(str(path), format="LAMMPSDUMP", topology_format="LAMMPSDUMP",
                                additional_columns=columns, dt=1.0)
        except Exception as exc:
            raise EngineError(f"cannot read dump {path.name}: {_why(exc)}") from exc


def read_columns(path: Path, columns: list[str], ids, scene) -> tuple[np.ndarray, dict]:
    """Steps (F,) and each column as (F, atoms) float64, atoms in id order; every
    frame must hold exactly the atom ids ``ids``, and every value be finite (else
    the run of ``scene`` blew up)."""
    path = Path(path)
    ids = np.asarray(ids, dtype=np.int64)
    atoms = len(ids)
    if not path.exists():
        raise EngineError(f"dump {path.name} was not written")
    if path.stat().st_size == 0:
        raise EngineError(f"dump {path.name} is empty")
    u = _universe(path, [ID, *columns])
    if u.atoms.n_atoms != atoms:
        raise EngineError(f"dump {path.name} has {u.atoms.n_atoms} atoms per frame, expected {atoms}")
    steps = []
    data = {c: [] for c in columns}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")   # a frame lacking a column is refused below
            for ts in u.trajectory:
                steps.append(int(ts.data["step"]))
                for c in [ID, *columns]:
                    if c not in ts.data or len(ts.data[c]) != atoms:
                        raise EngineError(f"dump {path.name}: frame at step {steps[-1]} lacks {c}")
                if not np.array_equal(ts.data[ID], ids):
                    raise EngineError(f"dump {path.name}: frame at step {steps[-1]} holds other "
                                      "atoms than the scene's; the dump is corrupt")
                for c in columns:
                    data[c].append(np.asarray(ts.data[c], dtype=np.float64))
    except (ValueError, IndexError, EOFError, OSError) as exc:
        raise EngineError(f"dump {path.name} is truncated or corrupt: {_why(exc)}") from exc
    arrays = {c: np.array(v).reshape(len(steps), atoms) for c, v in data.items()}
    for c, values in arrays.items():
        bad = ~np.isfinite(values)
        if bad.any():
            frame, atom = (int(i[0]) for i in np.nonzero(bad))
            raise StabilityError("LAMMPS", f"{path.name} holds {c} = {values[frame, atom]} for "
                                 f"atom {ids[atom]}, not a finite number", int(steps[frame]),
                                 guard.suggested_timestep(scene, scene.dt))
    return np.array(steps, dtype=np.int64), arrays


def expected_probe_steps(scene, k: int) -> np.ndarray:
    """Steps at which segment k samples the probes (step 0 belongs to segment 0)."""
    ends = scene.segment_ends
    start = ends[k - 1] if k else -1
    every = scene.sample_every
    first = (start // every + 1) * every
    return np.arange(first, ends[k] + 1, every, dtype=np.int64)


def _span(steps) -> str:
    if len(steps) == 0:
        return "no frames"
    return f"{len(steps)} frame{'s' * (len(steps) > 1)} (steps {steps[0]} to {steps[-1]})"


def read_probe_segment(folder: Path, scene, k: int):
    """Segment k's probe dump: (steps, velocity (T, P), displacement (T, P))."""
    steps, cols = read_columns(Path(folder) / deck.PROBE_DUMP.format(k=k),
                               [VELOCITY, DISPLACEMENT], scene.probe_grains, scene)
    want = expected_probe_steps(scene, k)
    if not np.array_equal(steps, want):
        raise EngineError(f"dump {deck.PROBE_DUMP.format(k=k)} holds {_span(steps)}, expected "
                          f"{_span(want)}; it is truncated or the run is incomplete")
    return steps, cols[VELOCITY], cols[DISPLACEMENT]


def read_snapshot_segment(folder: Path, scene, k: int):
    """Segment k's snapshots: (steps, velocity (S, N)); empty where it has none."""
    want = deck.segment_snapshots(scene)[k]
    if not want:
        return np.zeros(0, dtype=np.int64), np.zeros((0, scene.grains))
    steps, cols = read_columns(Path(folder) / deck.SNAPSHOT_DUMP.format(k=k), [VELOCITY],
                               np.arange(1, scene.grains + 1), scene)
    if list(steps) != want:
        raise EngineError(f"dump {deck.SNAPSHOT_DUMP.format(k=k)} holds {_span(steps)}, expected "
                          f"{_span(want)}; it is truncated or the run is incomplete")
    return steps, cols[VELOCITY]


def join(parts) -> tuple:
    """Concatenate per-segment tuples of arrays along the first axis."""
    return tuple(np.concatenate(arrays) for arrays in zip(*parts))


def read_probes(folder: Path, scene):
    """Every segment's probes: (steps, velocity (T, P), displacement (T, P))."""
    return join(read_probe_segment(folder, scene, k) for k in range(len(scene.segment_ends)))


def read_snapshots(folder: Path, scene):
    """Every segment's snapshots: (steps, velocity (S, N))."""
    return join(read_snapshot_segment(folder, scene, k) for k in range(len(scene.segment_ends)))


def trajectory(scene, probes, snapshots) -> Trajectory:
    """A Trajectory from what read_probes and read_snapshots return."""
    steps, velocity, displacement = probes
    snap_steps, snap_v = snapshots
    return Trajectory(time=steps * scene.dt, grain=scene.probe_grains.copy(), velocity=velocity,
                      displacement=displacement,
                      snapshot_time=np.asarray(snap_steps, dtype=float) * scene.dt,
                      snapshot_velocity=snap_v)


def read_run(folder: Path, scene) -> Trajectory:
    """The run's probe series and snapshots as a Trajectory."""
    return trajectory(scene, read_probes(folder, scene), read_snapshots(folder, scene))
