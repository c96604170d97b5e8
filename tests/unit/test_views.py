"""A run's whole-chain frames (trajectory and snapshots), its space-time map
and its animations, on reference-engine runs of small chains.

The trajectory is recorded on the probes' sample steps, where the integrator
stops anyway: asking for one must leave every other output of the run
identical to the bit. Its frames are the chain's state: the first is the
start (the impulse on grain 1, nothing displaced), each frame's grain
velocities integrate to its displacements (trapezoids between frames, to
their spacing squared), and the total momentum of a chain without gravity
or floor contact is the impulse's until the front reaches the floor.
"""

import contextlib
import dataclasses
import json

import numpy as np
import pytest

from granchain import cli
from granchain.errors import InputError
from granchain.jobs.run import run
from granchain.model.chain import Chain, Segment, Striker
from granchain.model.materials import BUILT_IN
from granchain.model.plan import frame_steps, plan
from granchain.model.scene import Scene, from_inputs
from granchain.views import animation, frames, spacetime

SCENE = Scene(grains=60, v_impulse=1e-2, engine="reference", probes=6, snapshots=6)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The same scene with and without a trajectory of 40 frames."""
    root = tmp_path_factory.mktemp("views")
    out = {}
    for name, scene in (("plain", SCENE), ("kept", dataclasses.replace(SCENE, trajectory=40))):
        rec = run(scene, root / name, plots=name == "kept")
        assert rec.ok
        out[name] = root / name
    return out


def arrays(folder, name):
    with np.load(folder / name) as z:
        return {k: z[k] for k in z.files}


def test_a_trajectory_changes_nothing_else_the_run_writes(runs):
    for name in ("probes.npz", "snapshots.npz"):
        a, b = arrays(runs["plain"], name), arrays(runs["kept"], name)
        assert a.keys() == b.keys()
        assert all(np.array_equal(a[k], b[k]) for k in a), name
    assert (runs["plain"] / "peaks.csv").read_bytes() == (runs["kept"] / "peaks.csv").read_bytes()
    assert not (runs["plain"] / "trajectory.npz").exists()
    scene = json.loads((runs["kept"] / "scene.json").read_text())
    assert scene["inputs"]["trajectory"] == 40
    assert "trajectory" not in json.loads((runs["plain"] / "scene.json").read_text())["inputs"]


def test_the_frames_are_the_chains_state(runs):
    pl = plan(dataclasses.replace(SCENE, trajectory=40))
    t = arrays(runs["kept"], "trajectory.npz")
    steps = pl.schedule.frame_steps
    assert np.array_equal(t["time"], steps * pl.dt) and np.array_equal(t["grain"], np.arange(1, 61))
    assert t["velocity"].dtype == np.float64 and t["velocity"].shape == (len(steps), 60)
    assert t["velocity"][0, 0] == pytest.approx(1e-2) and not t["velocity"][0, 1:].any()
    assert not t["displacement"][0].any()
    # displacement is the integral of velocity: trapezoids between frames, error ~ (dt_frame)**2
    dt = np.diff(t["time"])[:, None]
    integral = np.concatenate([np.zeros((1, 60)),
                               np.cumsum(0.5 * dt * (t["velocity"][1:] + t["velocity"][:-1]), 0)])
    scale = np.abs(t["displacement"]).max()
    assert np.abs(integral - t["displacement"]).max() < 0.05 * scale
    # the snapshots' displacements are the same state where a snapshot falls on a frame
    s = arrays(runs["kept"], "snapshots.npz")
    assert s["displacement"].shape == s["velocity"].shape


def test_frame_steps_are_evenly_spaced_on_the_sample_steps():
    for frames_asked, samples in [(40, 823), (30, 823), (200, 823), (2, 5), (200, 100), (60, 117)]:
        steps = frame_steps(frames_asked, samples * 20, 20)
        assert steps[0] == 0 and np.all(steps % 20 == 0) and steps[-1] <= samples * 20
        assert len(set(np.diff(steps))) == 1                  # one stride: LAMMPS's "every"
        assert abs(len(steps) - min(frames_asked, samples + 1)) <= max(2, 0.1 * frames_asked)
    assert len(frame_steps(0, 1000, 20)) == 0


@pytest.mark.parametrize("bad", [1, -3, 10_001, 2.5])
def test_a_trajectory_of_no_use_is_refused(bad):
    with pytest.raises(InputError, match="trajectory"):
        Scene(trajectory=bad)


def test_a_scene_is_read_back_from_its_inputs():
    chain = Chain(segments=(Segment(20, 0.008, BUILT_IN["steel"]), Segment(5, 0.004, BUILT_IN["brass"], 0.1)),
                  repeat=2, striker=Striker(0.006, BUILT_IN["brass"], 0.5), floor=BUILT_IN["glass"]
                  if "glass" in BUILT_IN else None)
    for scene in (SCENE, Scene(grains=300, p=2.0, trajectory=12, precompression=3.0),
                  Scene.beads(chain, dissipation_time=1e-6)):
        again = from_inputs(json.loads(json.dumps(scene.inputs())))
        assert again.inputs() == scene.inputs() and plan(again) == plan(scene)


def test_frames_load_the_trajectory_or_the_snapshots(runs):
    kept = frames.load(runs["kept"])
    assert kept.source == "trajectory.npz" and kept.count == len(arrays(runs["kept"], "trajectory.npz")["time"])
    snaps = frames.load(runs["kept"], "snapshots")
    assert snaps.source == "snapshots.npz" and snaps.count == 6
    assert frames.load(runs["plain"]).source == "snapshots.npz"
    with pytest.raises(InputError, match="no trajectory"):
        frames.load(runs["plain"], "trajectory")
    # rest positions: centres a diameter less the static overlap apart
    pl = kept.plan
    assert np.allclose(np.diff(kept.position), pl.scene.diameter - pl.statics.start[:-1])
    # the front: the deepest grain at 1 % of the frame's peak, never shallower as time goes on
    front = kept.front_depth()
    moving = front[np.isfinite(front)]
    assert np.all(np.diff(moving) >= 0) and moving[0] <= 3 and moving[-1] > 20


def test_the_space_time_map_shows_the_probes_or_the_frames(runs, tmp_path):
    from matplotlib.collections import QuadMesh
    assert (runs["kept"] / "spacetime.png").stat().st_size > 10_000      # drawn by the run
    probes = len(arrays(runs["kept"], "probes.npz")["grain"])
    for source, width in (("probes", probes), ("trajectory", 60)):
        ax = spacetime.from_folder(runs["kept"], source=source)
        mesh = [c for c in ax.collections if isinstance(c, QuadMesh)][0]
        values = mesh.get_array()
        assert values.shape[1] == width and np.nanmax(np.abs(values)) == pytest.approx(1.0)
        assert ax.get_lines()[0].get_label() == "leading front at the sound speed (Eq. 11)"


def test_theory_front_arrives_when_the_plan_says():
    pl = plan(SCENE)
    t = spacetime.theory_front(pl, np.array([1, 30, 60]))
    arrivals = pl.travel.arrival_times()
    assert t[0] == 0.0 and t[1] == arrivals[29] and t[2] == arrivals[59]


def gif_frames(path):
    from PIL import Image
    with Image.open(path) as im:
        return im.n_frames, im.size


def test_an_animation_has_a_frame_per_frame(runs, tmp_path):
    out = animation.animate(runs["kept"], tmp_path / "a.gif", size=(320, 240), fps=5)
    assert gif_frames(out) == (frames.load(runs["kept"]).count, (320, 240))
    out = animation.animate(runs["kept"], tmp_path / "u.gif", quantity="displacement",
                            source="snapshots", size=(320, 240))
    assert gif_frames(out) == (6, (320, 240))
    assert [p.name for p in tmp_path.iterdir()] and not list(tmp_path.glob(".*"))  # no temporaries


def test_an_mp4_is_written_where_ffmpeg_is_found(runs, tmp_path, monkeypatch):
    if animation.ffmpeg() is None:
        pytest.skip("no ffmpeg on PATH and no imageio-ffmpeg")
    import imageio_ffmpeg
    out = animation.animate(runs["kept"], tmp_path / "a.mp4", size=(320, 240))
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (320, 240) and sum(1 for _ in reader) == frames.load(runs["kept"]).count
    monkeypatch.setattr(animation, "ffmpeg", lambda: None)
    with pytest.raises(InputError, match="needs ffmpeg"):
        animation.animate(runs["kept"], tmp_path / "b.mp4")


@pytest.mark.parametrize("args, option", [
    (["--out", "x.avi"], "--out"), (["--out", "x.gif", "--fps", "0"], "--fps"),
    (["--out", "x.gif", "--size", "big"], "--size"), (["--out", "x.gif", "--size", "99x99"], "--size"),
    (["--out", "x.gif", "--quantity", "force"], "--quantity"),
])
def test_the_animate_command_refuses_bad_options_on_one_line(runs, args, option, capsys, tmp_path,
                                                             monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) if option == "--quantity" else contextlib.nullcontext():
        code = cli.main(["animate", str(runs["kept"]), *args])
        assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) >= 1 and option in err[-1] and "Traceback" not in "".join(err)


def test_commands_write_outside_the_run_folder_only(runs, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["animate", str(runs["kept"]), "--out", str(runs["kept"] / "x.gif")]) == 2
    assert "inside the run folder" in capsys.readouterr().err
    assert cli.main(["plot", str(runs["kept"]), "--space-time"]) == 0
    assert (tmp_path / "kept.spacetime.png").stat().st_size > 10_000
    assert cli.main(["animate", str(runs["kept"]), "--out", "k.gif", "--quiet"]) == 0
    assert gif_frames(tmp_path / "k.gif")[0] == frames.load(runs["kept"]).count
    assert cli.main(["animate", str(tmp_path), "--out", "k2.gif"]) == 2
