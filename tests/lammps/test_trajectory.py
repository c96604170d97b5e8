"""LAMMPS's whole-chain frames and snapshots against the reference's.

A run that keeps a trajectory dumps the whole chain every so many steps
(``frames.dump``, read back and deleted: the run keeps ``trajectory.npz``),
and its snapshots now carry displacements too. Both engines record the same
steps, so LAMMPS's frames must be the reference's to the run's own
cross-check tolerance (a relative velocity difference; displacements the same
relative to their largest), on the table deck and on the granular one.
"""

import dataclasses

import numpy as np
import pytest

from granchain.jobs.run import run
from granchain.model.chain import Chain, Segment
from granchain.model.materials import BUILT_IN
from granchain.model.scene import Scene

PROGRAM = Scene(grains=200, v_impulse=1e-2, probes=6, snapshots=8, trajectory=30)
BEADS = Scene.beads(Chain(segments=(Segment(30, 0.008, BUILT_IN["steel"]),)), v_impulse=0.5,
                    gravity=0.0, probes=6, snapshots=8, trajectory=30, dissipation_time=1e-6)


def arrays(folder, name):
    with np.load(folder / name) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize("scene", [PROGRAM, BEADS], ids=["table", "granular"])
def test_lammps_keeps_the_frames_the_reference_computes(scene, tmp_path):
    rec = run(scene, tmp_path / "lammps", plots=False)
    assert rec.ok, rec.message
    ref = run(dataclasses.replace(scene, engine="reference"), tmp_path / "ref", plots=False)
    assert ref.ok
    assert not list((tmp_path / "lammps").glob("frames*.dump"))     # read, then deleted
    tol = rec.crosscheck["tolerance"]
    for name in ("trajectory.npz", "snapshots.npz"):
        a, b = arrays(tmp_path / "lammps", name), arrays(tmp_path / "ref", name)
        assert np.array_equal(a["time"], b["time"]), name
        for q in ("velocity", "displacement"):
            scale = np.abs(b[q]).max()
            assert scale > 0 and np.abs(a[q] - b[q]).max() <= tol * scale, (name, q)
    frames = arrays(tmp_path / "lammps", "trajectory.npz")
    assert len(frames["time"]) >= 25 and frames["velocity"].shape[1] == frames["grain"].size


def test_a_sweep_keeps_each_scenes_trajectory_and_animation(tmp_path):
    import granchain
    from PIL import Image
    table = granchain.sweep(tmp_path / "sweep", grains=40, v_impulse=[1e-2, 2e-2], gravity=0,
                            engine="reference", trajectory=20, animate=True, jobs=1)
    assert [r["status"] for r in table.rows] == ["ok", "ok"]
    for folder in sorted(p for p in (tmp_path / "sweep" / "scenes").iterdir()
                         if not p.name.startswith(".")):
        frames = arrays(folder, "trajectory.npz")
        with Image.open(folder / "animation.gif") as im:
            assert im.n_frames == len(frames["time"]) >= 15
    assert not list((tmp_path / "sweep" / "scenes").glob("*/*.dump"))
