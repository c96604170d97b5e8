"""A run folder's whole-chain frames, as viewers, animations and exports read them.

A run keeps the whole chain at its snapshots (``snapshots.npz``: the leading
peak at log-spaced depths) and, where the scene asked (``--trajectory``), at
frames evenly spaced in time (``trajectory.npz``). ``load`` reads either, with
the grains' rest positions and the run's units, from the run's own files: its
scene is planned again (``from_inputs``) for what the files do not hold.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from .. import record
from ..errors import InputError
from ..model.plan import Plan, plan as make_plan
from ..model.scene import from_inputs

TRAJECTORY = record.RUN_FILES["trajectory"]
SNAPSHOTS = record.RUN_FILES["snapshots"]
SOURCES = ("auto", "trajectory", "snapshots")


@dataclasses.dataclass(frozen=True, eq=False)
class Frames:
    """The whole chain at ``time`` (F,): ``velocity`` and ``displacement`` (F, N)
    of the grains numbered ``grain`` (N,) (0 is a striker), positive downward,
    from their rest ``position`` (N,) (grain centres, the first at 0). All in the
    run's output units, named in ``units`` (``time``, ``velocity``, ``length``).
    ``source``: the file they were read from; ``plan``: the run's plan."""

    time: np.ndarray
    grain: np.ndarray
    velocity: np.ndarray
    displacement: np.ndarray | None
    position: np.ndarray
    units: dict
    source: str
    plan: Plan

    @property
    def count(self) -> int:
        return len(self.time)

    def quantity(self, name: str) -> np.ndarray:
        """``velocity`` or ``displacement`` (F, N); a clear error where the file lacks it."""
        if name not in QUANTITIES:
            raise InputError("--quantity", name, f"expected one of {', '.join(QUANTITIES)}")
        if name == "displacement" and self.displacement is None:
            raise InputError("--quantity", name, f"{self.source} holds no displacements (written "
                                                 "before runs kept them); run the scene again")
        return getattr(self, name)

    def front_depth(self, threshold: float = 0.01) -> np.ndarray:
        """The leading front's depth in each frame (F,): the deepest grain whose
        speed reaches ``threshold`` of the frame's largest (grain numbers; NaN
        in a frame at rest)."""
        speed = np.abs(self.velocity)
        top = speed.max(axis=1, keepdims=True) if speed.size else np.zeros((len(speed), 1))
        moving = (speed >= threshold * top) & (top > 0)
        deepest = np.where(moving.any(axis=1),
                           len(self.grain) - 1 - np.argmax(moving[:, ::-1], axis=1), -1)
        return np.where(deepest >= 0, self.grain[np.maximum(deepest, 0)], np.nan).astype(float)


QUANTITIES = ("velocity", "displacement")
UNIT_KEYS = {"velocity": "velocity", "displacement": "length"}


def target(out, option: str = "--out", run=None) -> Path:
    """A file to write, resolved, its folder made; refused on one line where it
    is a folder, its folder cannot be made, or it lies inside the published run
    folder ``run`` (which is replaced whole, never added to: its manifest would
    no longer match)."""
    if not str(out).strip():
        raise InputError(option, str(out), "expected a file name")
    out = Path(out).expanduser().resolve()
    if out.is_dir():
        raise InputError(option, str(out), "expected a file, and this is a folder")
    if run is not None and Path(run).expanduser().resolve() in out.parents:
        raise InputError(option, str(out), f"lies inside the run folder {run}, which a run "
                                           "publishes whole; write it elsewhere")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(option, str(out), f"its folder cannot be made ({exc.strerror})") from None
    return out


def run_plan(folder: Path) -> Plan:
    """The plan of the run stored in ``folder``, from its ``scene.json``."""
    folder = Path(folder)
    try:
        doc = json.loads((folder / record.SCENE).read_text())
        inputs = doc["inputs"]
    except FileNotFoundError:
        raise InputError("DIR", str(folder), "is not a run folder (no scene.json)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise InputError("DIR", str(folder), f"its scene.json does not read ({exc})") from None
    return make_plan(from_inputs(inputs))


def output_units(pl: Plan, values, unit: str):
    """``values`` in the run's units, in its output units (SI for a physical scene)."""
    st = pl.statics
    return values * getattr(st.units, unit) if st.units.system == "si" else values


def diameters(pl: Plan) -> np.ndarray:
    """The integrated grains' diameters (N,), in the run's output units."""
    st = pl.statics
    d = np.asarray(st.diameters, float) if st.diameters is not None else \
        np.full(st.grains, float(pl.scene.diameter))
    return output_units(pl, d, "length")


def rest_positions(pl: Plan) -> np.ndarray:
    """The integrated grains' centres at t = 0 (N,), positive downward from the
    first one's, in the run's output units: diameters less the overlaps."""
    d = diameters(pl)
    start = output_units(pl, np.asarray(pl.statics.start, float), "length")
    return np.concatenate([[0.0], np.cumsum(0.5 * (d[:-1] + d[1:]) - start[:len(d) - 1])])


def timestep(pl: Plan) -> float:
    """The run's time step in its output units."""
    return float(output_units(pl, pl.dt, "time"))


def units(pl: Plan) -> dict:
    """The names of the run's output units of time, velocity and length."""
    names = record.unit_names(pl)
    return {k: names[k] for k in ("time", "velocity", "length")}


def from_trajectory(traj, pl: Plan) -> Frames:
    """The frames of a run in memory (``engines.trajectory.Trajectory``, in the
    output's units): its trajectory's where it keeps one, else its snapshots'."""
    kept = traj.frame_time is not None
    return Frames(time=traj.frame_time if kept else traj.snapshot_time,
                  grain=np.arange(pl.statics.first_grain,
                                  pl.statics.first_grain + pl.statics.grains),
                  velocity=traj.frame_velocity if kept else traj.snapshot_velocity,
                  displacement=traj.frame_displacement if kept else traj.snapshot_displacement,
                  position=rest_positions(pl), units=units(pl),
                  source=TRAJECTORY if kept else SNAPSHOTS, plan=pl)


def load(folder, source: str = "auto") -> Frames:
    """The frames of the run in ``folder``: its trajectory where it kept one
    (``source="auto"``), else its snapshots; or the one ``source`` names."""
    folder = Path(folder).expanduser()
    if source not in SOURCES:
        raise InputError("--frames", source, f"expected one of {', '.join(SOURCES)}")
    if not folder.is_dir():
        raise InputError("DIR", str(folder), "no such run folder")
    name = {"trajectory": TRAJECTORY, "snapshots": SNAPSHOTS}.get(source)
    if name is None:
        name = TRAJECTORY if (folder / TRAJECTORY).exists() else SNAPSHOTS
    path = folder / name
    if not path.exists():
        why = ("the run kept no trajectory (run it with --trajectory)" if name == TRAJECTORY
               else "the run measured nothing (see its scene.json)")
        raise InputError("DIR", str(folder), f"has no {name}: {why}")
    pl = run_plan(folder)
    try:
        with np.load(path) as z:
            arrays = {k: np.asarray(z[k], float) for k in z.files}
        time, velocity = arrays["time"], arrays["velocity"]
    except (OSError, ValueError, KeyError) as exc:
        raise InputError("DIR", str(folder), f"its {name} does not read ({exc})") from None
    first = pl.statics.first_grain
    grain = arrays.get("grain", np.arange(first, first + velocity.shape[1])).astype(int)
    if velocity.shape != (len(time), len(grain)) or len(grain) != pl.statics.grains:
        raise InputError("DIR", str(folder), f"its {name} holds {velocity.shape} velocities, "
                                             f"not {len(time)} frames of {pl.statics.grains} grains")
    return Frames(time=time, grain=grain, velocity=velocity,
                  displacement=arrays.get("displacement"), position=rest_positions(pl),
                  units=units(pl), source=name, plan=pl)
