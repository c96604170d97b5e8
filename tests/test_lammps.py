"""The real engine on small chains."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from workflow import deck, dumps, engine, pipeline
from workflow.errors import EngineError
from workflow.scene import Scene

pytestmark = pytest.mark.lammps


def _lmp_executable():
    exe = Path(sys.prefix) / "bin" / "lmp"
    return str(exe) if exe.exists() else shutil.which("lmp")


def test_quiet_chain_stays_at_rest(tmp_path):
    s = Scene(grains=1000, v_impulse=0.0, duration=15.0)
    res = pipeline.run_scene(s, tmp_path / "quiet")
    probes = np.load(tmp_path / "quiet" / "probes.npz")
    steps, snaps = dumps.read_snapshots(tmp_path / "quiet", s)
    assert probes["time"][-1] == pytest.approx(15.0, abs=s.dt * s.sample_every)
    # a carelessly sized table rings at 1e-4 (see the digest); the bar is 5e-7
    assert np.abs(probes["velocity"]).max() <= 5e-7
    assert np.abs(snaps).max() <= 5e-7
    assert res.summary["exponents"] == {q: None for q in res.summary["exponents"]}


def test_weak_scene_matches_reference_and_files_are_complete(tmp_path):
    s = Scene(grains=400)
    res = pipeline.run_scene(s, tmp_path / "weak")
    out = tmp_path / "weak"
    assert res.summary["crosscheck"]["max_rel_velocity_diff"] <= 1e-5
    for name in pipeline.FILES.values():
        assert (out / name).exists(), name
    npz = np.load(out / "probes.npz")
    assert set(npz.files) == {"time", "grain", "velocity", "displacement"}
    assert npz["velocity"].shape == (len(npz["time"]), len(npz["grain"]))
    scene = json.loads((out / "scene.json").read_text())
    assert scene["inputs"]["grains"] == 400 and scene["versions"]["lammps"]
    header = (out / "peaks.csv").read_text().splitlines()[0].split(",")
    assert header[:8] == ["grain", "depth", "v_peak", "t_peak", "a_peak", "t_arrival",
                          "rise_time", "speed"]
    assert not list(tmp_path.glob(".weak.*"))       # no staging left behind


def test_dumps_are_read_at_full_precision(tmp_path):
    s = Scene(grains=100, duration=1.0)
    pipeline.run_scene(s, tmp_path / "r")
    steps, v, d = dumps.read_probes(tmp_path / "r", s)
    lines = (tmp_path / "r" / deck.PROBE_DUMP.format(k=0)).read_text().splitlines()
    k = lines.index("ITEM: ATOMS id x y z vz c_disp[3]")
    # the first frame's second probe, as written with 17 digits: parsed back exactly
    fields = lines[k + 2].split()
    assert v[0, 1] == float(fields[4]) and d[0, 1] == float(fields[5])
    last = len(steps) - 1
    assert np.abs(v[last]).max() > 0 and v.dtype == np.float64


def test_deck_runs_unchanged_with_lmp(tmp_path):
    s = Scene(grains=150, duration=2.0)
    for name, text in deck.build(s).items():
        (tmp_path / name).write_text(text)
    exe = _lmp_executable()
    assert exe, "the lammps wheel ships an lmp executable"
    subprocess.run([exe, "-in", deck.INPUT, "-nocite", "-screen", "none"], cwd=tmp_path,
                   check=True, timeout=120)
    dumped = sorted(tmp_path.glob("*.dump"))
    assert len(dumped) > len(s.segment_ends)        # probes and snapshots, per segment
    standalone = {f.name: f.read_text() for f in dumped}
    for f in dumped:
        f.unlink()
    engine.run_lammps(tmp_path, deck.INPUT)
    assert {f.name: f.read_text() for f in sorted(tmp_path.glob("*.dump"))} == standalone


def test_lammps_errors_carry_lammps_message(tmp_path):
    # an impulse 300 times the one the table was sized for: overlaps leave the table
    s = Scene(grains=50, duration=5.0)
    files = deck.build(s)
    files[deck.INPUT] = files[deck.INPUT].replace("velocity        top set 0.0 0.0 0.001",
                                                  "velocity        top set 0.0 0.0 0.3")
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    with pytest.raises(EngineError, match="Pair distance < table inner cutoff"):
        engine.run_lammps(tmp_path, deck.INPUT)
    assert (tmp_path / deck.LOG).exists()


@pytest.mark.parametrize("p", [1.5, 2.0])
def test_two_grain_collision_in_lammps(tmp_path, p):
    """The written table in LAMMPS: two free grains (g = 0) collide head on; the
    contact lasts the closed-form time and the grains swap velocities."""
    import math
    s = Scene(grains=2, gravity=0.0, v_impulse=1.0, p=p)
    d0, mu = s.deck_diameter, s.mass / 2
    q = 1.0 / (p + 1)
    dmax = (mu * (p + 1) / (2 * s.eta)) ** q
    t_contact = 2 * dmax * math.sqrt(math.pi) * math.gamma(1 + q) / math.gamma(0.5 + q)
    dt = t_contact / 2000
    (tmp_path / deck.TABLE).write_text(deck.table_text(s))
    (tmp_path / "in.pair").write_text("\n".join([
        "units lj", "atom_style atomic", "atom_modify map array", "boundary f f m",
        f"region box block -1 1 -1 1 -1 {3 * d0!r} units box", "create_box 1 box",
        "create_atoms 1 single 0 0 0 units box", f"create_atoms 1 single 0 0 {d0!r} units box",
        f"mass 1 {s.mass!r}", f"pair_style table spline {s.table_length}",
        f"pair_coeff 1 1 {deck.TABLE} {deck.TABLE_KEYWORD} {d0!r}",
        "group one id 1", "velocity one set 0 0 1.0 units box", "fix nve all nve",
        f"timestep {dt!r}", "variable gap equal z[2]-z[1]",
        'variable v1 equal vz[1]', 'variable v2 equal vz[2]',
        'fix out all print 1 "${gap} ${v1} ${v2}" file gap.txt screen no title ""',
        "run 3000", ""]))
    engine.run_lammps(tmp_path, "in.pair")
    gap, v1, v2 = np.loadtxt(tmp_path / "gap.txt").T
    overlap = d0 - gap                 # row k is step k (fix print starts at step 0)
    k = int(np.flatnonzero(overlap[1:] <= 0)[0])
    t_end = (k + overlap[k] / (overlap[k] - overlap[k + 1])) * dt
    # Verlet and the spline table: contact time to O(dt^2) and ~1e-8, far inside 1e-5
    assert t_end == pytest.approx(t_contact, rel=1e-5)
    np.testing.assert_allclose(v1 + v2, 1.0, rtol=0, atol=1e-12)     # momentum
    assert v1[-1] == pytest.approx(0.0, abs=1e-5) and v2[-1] == pytest.approx(1.0, rel=1e-5)
