"""Exports of a run's frames, read back by readers other than the writer.

Runs of the reference engine on small chains (40 grains in program units, and
40 steel beads under a brass striker in SI) keep 20 frames of the whole chain
(``trajectory``: about 20, evenly in time); each export is read back by ASE, MDAnalysis, xarray or scipy
and compared with the float64 arrays the run stored. The contract is bit for
bit: every float is written so it round-trips (``repr``, ``%.17g``, netCDF's
doubles). The one tolerance is MDAnalysis's XYZ reader, which holds
coordinates as float32 by design: its z must be the float32 rounding of the
stored float64, no more and no less.
"""

import shutil
import sys
import warnings

import numpy as np
import pytest

from granchain.errors import InputError
from granchain.jobs.run import run
from granchain.model.chain import Chain, Segment, Striker
from granchain.model.materials import BUILT_IN
from granchain.model.scene import Scene
from granchain.views import export, frames

FRAMES = 20              # asked for; the plan keeps about so many (``model.plan.frame_steps``)


@pytest.fixture(scope="module")
def program_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export") / "program"
    scene = Scene(grains=40, v_impulse=1e-2, engine="reference", probes=4, snapshots=4,
                  trajectory=FRAMES)
    assert run(scene, folder, plots=False).ok
    return folder


@pytest.fixture(scope="module")
def bead_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("export") / "beads"
    chain = Chain(segments=(Segment(40, 0.008, BUILT_IN["steel"]),),
                  striker=Striker(0.006, BUILT_IN["brass"], 0.5))
    scene = Scene.beads(chain, snapshots=4, probes=4, engine="reference", trajectory=FRAMES)
    assert run(scene, folder, plots=False).ok
    return folder


RUNS = ("program_run", "bead_run")


def stored(folder, name="trajectory.npz"):
    """The run's own float64 arrays and the z they give (rest + displacement)."""
    with np.load(folder / name) as z:
        out = {k: z[k] for k in z.files}
    out["z"] = frames.load(folder).position + out["displacement"]
    return out


def mda_universe(path, **kwargs):
    import MDAnalysis as mda
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")      # "guessed all masses to 1.0": masses are not read
        return mda.Universe(str(path), **kwargs)


@pytest.mark.parametrize("which", RUNS)
def test_ase_reads_the_extxyz_bit_for_bit(which, request, tmp_path):
    import ase.io
    folder = request.getfixturevalue(which)
    want, pl = stored(folder), frames.load(folder).plan
    path = export.export(folder, tmp_path / "chain.extxyz", "extxyz")
    got = ase.io.read(path, index=":")
    assert len(got) == len(want["time"]) > 1
    si = pl.statics.units.system == "si"
    for k, atoms in enumerate(got):
        assert np.array_equal(atoms.positions[:, 2], want["z"][k])
        assert not atoms.positions[:, :2].any()
        assert np.array_equal(atoms.arrays["velo"][:, 2], want["velocity"][k])
        assert not atoms.arrays["velo"][:, :2].any()
        assert np.array_equal(atoms.arrays["displacement"], want["displacement"][k])
        assert np.array_equal(atoms.arrays["grain"], want["grain"])
        assert atoms.info["Time"] == want["time"][k]
        assert atoms.info["time_unit"] == ("s" if si else "program time")
        assert atoms.info["length_unit"] == ("m" if si else "program length")
        assert atoms.info["velocity_unit"] == ("m/s" if si else "program velocity")
        assert atoms.info["grain_count"] == len(want["grain"])
        assert atoms.info["source"] == "trajectory.npz"
        assert not atoms.pbc.any()
        # the box encloses the chain, which stands on its axis at x = y = 0
        lo = atoms.info["cell_origin"]
        hi = lo + np.diag(atoms.cell.array)
        assert (lo[:2] < 0).all() and (hi[:2] > 0).all()
        assert lo[2] < want["z"][k].min() and want["z"][k].max() < hi[2]


@pytest.mark.parametrize("which", RUNS)
def test_mdanalysis_reads_the_extxyz_at_its_float32(which, request, tmp_path):
    folder = request.getfixturevalue(which)
    want = stored(folder)
    path = export.export(folder, tmp_path / "chain.extxyz", "extxyz")
    u = mda_universe(path, format="XYZ")
    assert u.trajectory.n_frames == len(want["time"]) > 1 and u.atoms.n_atoms == len(want["grain"])
    for k, ts in enumerate(u.trajectory):
        # MDAnalysis's XYZ reader holds float32: the stored float64, rounded once
        assert np.array_equal(ts.positions[:, 2], np.float32(want["z"][k]))
    names = list(u.atoms.names)
    if which == "bead_run":
        assert names == ["S"] + ["steel"] * 40            # the striker, then the beads
    else:
        assert names == ["G"] * 40


@pytest.mark.parametrize("which", RUNS)
def test_mdanalysis_reads_the_dump_bit_for_bit_at_the_run_steps(which, request, tmp_path):
    folder = request.getfixturevalue(which)
    want, pl = stored(folder), frames.load(folder).plan
    path = export.export(folder, tmp_path / "chain.dump", "lammps-dump")
    # as the project reads LAMMPS's own dumps (engines.lammps.dumps): float64 columns
    u = mda_universe(path, format="LAMMPSDUMP", topology_format="LAMMPSDUMP",
                     additional_columns=["vz", "disp"], dt=1.0)
    assert u.trajectory.n_frames == len(want["time"]) > 1
    steps = []
    for k, ts in enumerate(u.trajectory):
        steps.append(ts.data["step"])
        assert np.array_equal(ts.data["vz"], want["velocity"][k])
        assert np.array_equal(ts.data["disp"], want["displacement"][k])
    si = pl.statics.units.system == "si"
    dt = pl.dt * pl.statics.units.time if si else pl.dt
    assert steps == np.rint(want["time"] / dt).astype(int).tolist()
    assert steps == pl.schedule.frame_steps.tolist()       # the steps the run took its frames at
    assert list(u.atoms.ids) == list(range(1, len(want["grain"]) + 1))
    striker = which == "bead_run"
    assert list(u.atoms.types) == ["2"] * striker + ["1"] * 40


@pytest.mark.parametrize("which", RUNS)
def test_xarray_and_scipy_read_the_netcdf_bit_for_bit(which, request, tmp_path):
    xr = pytest.importorskip("xarray")
    from scipy.io import netcdf_file
    folder = request.getfixturevalue(which)
    want, loaded = stored(folder), frames.load(folder)
    path = export.export(folder, tmp_path / "chain.nc", "netcdf")
    with xr.open_dataset(path, engine="scipy") as ds:
        assert ds.velocity.dims == ("time", "grain")
        for name, key in (("time", "time"), ("grain", "grain"), ("velocity", "velocity"),
                          ("displacement", "displacement"), ("position", "z")):
            assert np.array_equal(ds[name].values, want[key]), name
        assert ds.velocity.dtype == ds.time.dtype == np.float64
        assert np.array_equal(ds.rest_position.values, loaded.position)
        assert ds.time.attrs["units"] == loaded.units["time"]
        assert ds.velocity.attrs["units"] == loaded.units["velocity"]
        assert ds.displacement.attrs["units"] == ds.position.attrs["units"] == loaded.units["length"]
        assert ds.attrs["p"] == loaded.plan.scene.p
        assert ds.attrs["grains"] == len(want["grain"])
        assert ds.attrs["source"] == "trajectory.npz" and ds.attrs["title"]
    f = netcdf_file(path, "r", mmap=False)        # a reader other than the writer
    try:
        assert f.version_byte == 2                 # netCDF3, 64-bit offsets
        assert np.array_equal(f.variables["velocity"][:], want["velocity"])
        assert np.array_equal(f.variables["time"][:], want["time"])
        assert f.variables["velocity"].units.decode() == loaded.units["velocity"]
    finally:
        f.close()


def test_snapshots_export_at_their_own_steps(program_run, tmp_path):
    want, pl = stored(program_run, "snapshots.npz"), frames.load(program_run).plan
    assert len(want["time"]) > 1
    path = export.export(program_run, tmp_path / "snap.dump", "lammps-dump", source="snapshots")
    u = mda_universe(path, format="LAMMPSDUMP", topology_format="LAMMPSDUMP",
                     additional_columns=["vz"], dt=1.0)
    assert [ts.data["step"] for ts in u.trajectory] == pl.schedule.snapshot_steps.tolist()
    for k, ts in enumerate(u.trajectory):
        assert np.array_equal(ts.data["vz"], want["velocity"][k])


def test_frames_without_displacements_stand_at_rest_and_say_so(program_run, tmp_path):
    import ase.io
    old = tmp_path / "old"
    shutil.copytree(program_run, old)
    with np.load(old / "trajectory.npz") as z:
        kept = {k: z[k] for k in z.files if k != "displacement"}
    np.savez(old / "trajectory.npz", **kept)     # as runs wrote it before displacements were kept
    rest = frames.load(old).position
    atoms = ase.io.read(export.export(old, tmp_path / "old.extxyz", "extxyz"), index=":")
    assert "displacement" not in atoms[0].arrays
    assert all(np.array_equal(a.positions[:, 2], rest) for a in atoms)
    assert all(np.array_equal(a.arrays["velo"][:, 2], v) for a, v in zip(atoms, kept["velocity"]))
    text = export.export(old, tmp_path / "old.dump", "lammps-dump").read_text()
    assert "ITEM: ATOMS id type x y z vx vy vz radius\n" in text
    pytest.importorskip("xarray")
    import xarray as xr
    with xr.open_dataset(export.export(old, tmp_path / "old.nc", "netcdf"), engine="scipy") as ds:
        assert "displacement" not in ds and np.array_equal(ds.position.values[-1], rest)


def test_an_unknown_format_is_refused_naming_the_choices(program_run, tmp_path):
    with pytest.raises(InputError) as err:
        export.export(program_run, tmp_path / "x.pdb", "pdb")
    assert err.value.option == "--format"
    assert all(f in str(err.value) for f in export.FORMATS)
    assert not (tmp_path / "x.pdb").exists()


def test_an_out_that_is_a_folder_is_refused(program_run, tmp_path):
    with pytest.raises(InputError) as err:
        export.export(program_run, tmp_path, "extxyz")
    assert err.value.option == "--out" and "folder" in str(err.value)


def test_a_folder_that_is_no_run_is_refused(tmp_path):
    (tmp_path / "notes").mkdir()
    for folder in (tmp_path / "notes", tmp_path / "absent"):
        with pytest.raises(InputError) as err:
            export.export(folder, tmp_path / "x.extxyz", "extxyz")
        assert err.value.option == "DIR"
    assert not (tmp_path / "x.extxyz").exists()


def test_the_run_s_own_files_are_never_replaced(program_run):
    before = (program_run / "trajectory.npz").read_bytes()
    with pytest.raises(InputError) as err:
        export.export(program_run, program_run / "trajectory.npz", "netcdf")
    assert err.value.option == "--out"
    assert (program_run / "trajectory.npz").read_bytes() == before


def test_netcdf_without_xarray_says_what_to_install(program_run, tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)      # import xarray now fails
    with pytest.raises(InputError) as err:
        export.export(program_run, tmp_path / "x.nc", "netcdf")
    assert err.value.option == "--format"
    assert "pip install 'granchain[netcdf]'" in str(err.value)


def test_an_export_cut_short_leaves_nothing_under_its_name(program_run, tmp_path, monkeypatch):
    out = tmp_path / "cut.extxyz"
    out.write_text("the previous export\n")
    original = export.extxyz_frames

    def failing(fr):
        yield next(original(fr))
        raise KeyboardInterrupt
    monkeypatch.setattr(export, "extxyz_frames", failing)
    with pytest.raises(KeyboardInterrupt):
        export.export(program_run, out, "extxyz")
    assert out.read_text() == "the previous export\n"
    assert [p.name for p in tmp_path.iterdir()] == ["cut.extxyz"]      # no temporary left


def test_progress_is_told_and_the_suffix_need_not_match(program_run, tmp_path):
    said = []
    path = export.export(program_run, tmp_path / "frames.txt", "extxyz", progress=said.append)
    assert path == (tmp_path / "frames.txt").resolve() and path.read_text().startswith("40\n")
    n = frames.load(program_run).count
    assert said[-1] == f"extxyz: frame {n} of {n}" and len(said) <= 10
