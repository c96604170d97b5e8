"""LAMMPS's own domain decomposition: the deck under ``mpiexec -n 2`` (the
mpich wheel's) gives the serial run's observables."""

import numpy as np

from granchain import Scene, plan
from granchain.analysis import observables
from granchain.jobs import bench
from granchain.engines.lammps import names
from granchain.engines.lammps import style


def test_two_ranks_match_the_serial_run(tmp_path):
    """Each grain's force is the same two pair terms in the same order on either
    rank count, so the runs agree to the bit; the bound is the asked 1e-10."""
    pl = plan(Scene(grains=400))
    runs = {r: bench.lammps_once(pl, style.TAILORED, tmp_path / f"r{r}", ranks=r)[1] for r in (1, 2)}
    a, b = runs[1], runs[2]
    assert np.abs(a.velocity - b.velocity).max() <= 1e-10 * np.abs(a.velocity).max()
    assert np.abs(a.snapshot_velocity - b.snapshot_velocity).max() <= 1e-10 * np.abs(a.velocity).max()
    pa, pb = (observables.measure_probes(t.time, t.grain, t.velocity, t.displacement, pl.scene.v_impulse)
              for t in (a, b))
    ok = np.isfinite(pa.v_peak)
    assert ok.sum() > 10
    assert np.allclose(pa.v_peak[ok], pb.v_peak[ok], rtol=1e-10, atol=0)
    assert np.allclose(pa.t_peak[ok], pb.t_peak[ok], rtol=1e-10, atol=0)
    assert "1 by 1 by 2 MPI processor grid" in (tmp_path / "r2" / names.LOG).read_text()
