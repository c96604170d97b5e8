"""The drive (``model.drive``): its motions against their closed forms, the face's
statics, the reference's driven step, and every bad drive refused on one line
naming its field."""

import math

import numpy as np
import pytest

from granchain import InputError, Scene, plan
from granchain.engines.reference import driver
from granchain.model import contact
from granchain.model.chain import Chain, Segment, hertz_eta
from granchain.model.drive import Drive, motion
from granchain.model.materials import BUILT_IN

STEEL, BRASS = BUILT_IN["steel"], BUILT_IN["brass"]
CHAIN = Chain(segments=(Segment(count=20, diameter=8e-3, material=STEEL),))


def driven(drive, **inputs):
    return Scene.beads(CHAIN, **{"gravity": 0.0, "precompression": 10.0, "duration": 1e-3,
                                 "drive": drive, **inputs})


def test_a_sine_ramps_up_as_sin_squared_and_stops_after_its_cycles():
    m = motion(Drive("sine", amplitude=2.0, frequency=1.0, ramp=2, cycles=5), 1.0, 1.0, 10.0)
    t = np.linspace(0.0, 10.0, 10001)
    d, v = m(t)
    w = np.where(t < 2.0, np.sin(np.pi * t / 4.0) ** 2, 1.0)
    expected = np.where(t < 5.0, 2.0 * np.sin(2 * np.pi * t) * w, 0.0)
    assert np.abs(d - expected).max() < 1e-14                      # the closed form, to rounding
    # the velocity is the displacement's derivative (central differences, h**2 ~ 1e-7)
    inside = (t > 0.01) & (t < 4.99)
    assert np.abs(np.gradient(d, t) - v)[inside].max() < 1e-3 * np.abs(v).max()
    assert d[0] == 0.0 and v[0] == 0.0                              # the face starts at rest


def test_a_chirps_frequency_sweeps_linearly_and_it_holds_after_the_sweep():
    m = motion(Drive("chirp", amplitude=1.0, start=1.0, stop=5.0, sweep=4.0), 1.0, 1.0, 6.0)
    t = np.linspace(0.0, 6.0, 60001)
    d, v = m(t)
    phase = 2 * np.pi * (t + 0.5 * t * t)             # f(t) = 1 + t over the sweep
    assert np.abs(d - np.sin(phase))[t <= 4.0].max() < 1e-12
    assert np.all(d[t > 4.0] == d[np.searchsorted(t, 4.0)]) and np.all(v[t > 4.0] == 0.0)


def test_noise_has_its_rms_and_its_band():
    """A random-phase multisine on the lines k/T inside the band: its rms over the run
    (after the one-cycle ramp) is the one asked, to the ramp's share of the run; its
    spectrum has nothing outside the band but the spline's and the ramp's leakage."""
    duration = 200.0
    m = motion(Drive("noise", band=(1.0, 4.0), rms=0.5, seed=7), 1.0, 1.0, duration)
    t = np.linspace(0.0, duration, 2 ** 16, endpoint=False)
    d, _ = m(t)
    assert np.sqrt(np.mean(d ** 2)) == pytest.approx(0.5, rel=0.02)
    power = np.abs(np.fft.rfft(d)) ** 2
    f = np.fft.rfftfreq(len(t), t[1] - t[0])
    inside = (f >= 1.0) & (f <= 4.0)
    assert power[~inside].sum() < 2e-3 * power[inside].sum()        # 1.1e-3 measured
    again = motion(Drive("noise", band=(1.0, 4.0), rms=0.5, seed=7), 1.0, 1.0, duration)
    assert np.array_equal(again(t)[0], d)                           # a seed gives one signal


def test_a_signal_passes_through_its_samples_relative_to_the_first():
    times = np.linspace(0.0, 1.0, 11)
    values = 3.0 + np.sin(times)
    m = motion(Drive("signal", times=tuple(times), values=tuple(values), source="a.csv"),
               1.0, 1.0, 2.0)
    d, v = m(times)
    assert np.abs(d - (values - 3.0)).max() < 1e-15
    late = m(np.array([1.5]))
    assert late[0][0] == pytest.approx(np.sin(1.0) - 0.0, abs=1e-15) and late[1][0] == 0.0


def test_the_face_is_grain_0_a_flat_carrying_the_precompression():
    """Its contact with grain 1 is a sphere on a flat (of brass, or rigid): static
    overlap (F0 / eta_face)**(2/3); every contact below carries F0 (no gravity)."""
    for face in (None, BRASS):
        pl = plan(driven(Drive("sine", amplitude=1e-9, frequency=1e4, face=face)))
        st, u = pl.statics, pl.statics.units
        assert st.face and st.first_grain == 0 and st.grains == 21 and st.velocity == 0.0
        eta_face = hertz_eta(4e-3, STEEL, None, face) / u.scale_p(1.5)
        assert float(st.etas[0]) == pytest.approx(eta_face, rel=1e-15)
        f0 = 10.0 / u.force
        assert np.allclose(contact.force(st.overlaps, st.etas, 1.5), f0, rtol=1e-14)
        assert np.array_equal(st.start, st.overlaps)           # the face starts at the static overlap
        assert list(pl.schedule.probe_grains) == list(range(1, 21))   # every bead


def test_the_reference_holds_the_face_to_the_drive_at_every_step():
    pl = plan(driven(Drive("sine", amplitude=1e-9, frequency=1e4, ramp=2)))
    state = driver.start([pl], "verlet", pl.dt)
    start = float(state.psi[0, 0])
    seen = []
    driver.integrate(state, 200, lambda step, psi, v: seen.append((step, psi[0, 0], v[0, 0])))
    d, rate = pl.drive(np.array([s for s, _, _ in seen]) * pl.dt)
    assert np.array_equal([x for _, x, _ in seen], start + d)
    assert np.array_equal([u for _, _, u in seen], rate)


def test_the_compiled_driven_step_is_the_numpy_code_bit_for_bit():
    for drive, extra in ((Drive("sine", amplitude=1e-9, frequency=1e4, ramp=2), {}),
                         (Drive("noise", band=(1e3, 3e4), rms=1e-9, seed=1), {"dissipation_time": 2e-7}),
                         (Drive("signal", times=(0.0, 2e-4, 5e-4), values=(0.0, 0.01, 0.0),
                                column="force", source="f.csv"), {})):
        pl = plan(driven(drive, duration=2e-4, **extra))
        a, b = (driver.run(pl, kernel=k).trajectory for k in ("compiled", "numpy"))
        assert np.array_equal(a.velocity, b.velocity) and np.array_equal(a.force, b.force)


@pytest.mark.parametrize("inputs, field, words", [
    ({"v_impulse": 0.1}, "v_impulse", "a drive replaces the impulse"),
    ({"precompression": 0.0}, "precompression", "a drive needs a static load"),
    ({"duration": None}, "duration", "give a duration"),
])
def test_a_bad_driven_scene_is_refused_naming_the_field(inputs, field, words):
    with pytest.raises(InputError) as err:
        plan(driven(Drive("noise", band=(1e3, 3e4), rms=1e-9), **inputs))
    assert err.value.option == field and words in str(err.value)


def test_a_drive_beside_a_striker_is_refused():
    from granchain.model.chain import Striker
    chain = Chain(segments=CHAIN.segments, striker=Striker(8e-3, STEEL, 0.1))
    with pytest.raises(InputError) as err:
        plan(Scene.beads(chain, precompression=1.0, duration=1e-3,
                         drive=Drive("sine", amplitude=1e-9, frequency=1e4)))
    assert err.value.option == "drive" and "striker" in str(err.value)


@pytest.mark.parametrize("fields, where, words", [
    ({"kind": "square"}, "drive.kind", "expected one of"),
    ({"kind": "sine", "amplitude": "1 nm", "frequency": "-3 kHz"}, "drive.frequency", "> 0"),
    ({"kind": "sine", "amplitude": "1 nm"}, "drive.frequency", "needs it"),
    ({"kind": "sine", "amplitude": "1 kg", "frequency": "3 kHz"}, "drive.amplitude", "length"),
    ({"kind": "noise", "band": ["4 kHz", "1 kHz"], "rms": "1 nm"}, "drive.band", "lo below hi"),
    ({"kind": "chirp", "amplitude": "1 nm", "from": "1 kHz", "to": "2 kHz", "band": [1, 2]},
     "drive.band", "a chirp drive takes"),
    ({"kind": "signal", "file": "missing.csv"}, "drive.file", "cannot be read"),
    ({"kind": "sine", "amplitude": "1 nm", "frequency": "3 kHz", "rigid": True,
      "material": "brass"}, "drive.rigid", "rigid face has no material"),
])
def test_a_bad_drive_table_is_refused_on_one_line_naming_its_field(tmp_path, granchain_cli, fields,
                                                                   where, words):
    lines = ['precompression = "1 N"', "[[grains]]", "count = 10", 'diameter = "8 mm"',
             'material = "steel"', "[drive]"]
    for k, v in fields.items():
        lines.append(f"{k} = " + ("true" if v is True else repr(v).replace("'", '"')))
    (tmp_path / "d.toml").write_text("\n".join(lines) + "\n")
    ran = granchain_cli("run", "--scene", tmp_path / "d.toml", "--duration", "1 ms",
                        "--out", tmp_path / "out")
    assert ran.returncode == 2 and len(ran.stderr.strip().splitlines()) == 1, ran.stderr
    assert f"d.toml: {where}" in ran.stderr and words in ran.stderr, ran.stderr
    assert not (tmp_path / "out").exists()


def test_a_signal_file_that_does_not_read_is_refused_on_one_line(tmp_path, granchain_cli):
    (tmp_path / "bad.csv").write_text("time,displacement\n0,0\n1e-4,abc\n")
    (tmp_path / "x.csv").write_text("time,pressure\n0,0\n")
    for name, words in (("bad.csv", "line 3 is not two numbers"), ("x.csv", "expected the columns")):
        ran = granchain_cli("run", "--material", "steel", "--diameter", "8 mm", "--grains", "10",
                            "--precompression", "1 N", "--drive", "signal", "--drive-file",
                            tmp_path / name, "--out", tmp_path / "out")
        assert ran.returncode == 2 and len(ran.stderr.strip().splitlines()) == 1
        assert "--drive-file" in ran.stderr and words in ran.stderr, ran.stderr


def test_a_driven_scene_records_its_drive_and_is_rebuilt_from_the_record():
    from granchain.model.scene import from_inputs
    scene = driven(Drive("chirp", amplitude=1e-9, start=1e3, stop=3e4, ramp=2, face=BRASS))
    assert from_inputs(scene.inputs()) == scene
    assert scene.inputs()["drive"]["face"]["name"] == "brass"
    assert math.isclose(scene.inputs()["drive"]["from"], 1e3)


@pytest.mark.parametrize("drive", [
    Drive("sine", amplitude=1e-9, frequency=1e4, ramp=2),
    Drive("signal", times=(0.0, 1e-4, 2e-4), values=(0.0, 0.01, 0.0), column="force"),
], ids=["a-face", "a-force"])
def test_every_array_a_driven_run_stores_has_its_unit(drive, tmp_path):
    """``scene.json`` ``units.columns`` names the unit of every array of
    ``probes.npz`` and ``snapshots.npz``: the sensors' forces and the drive's series too."""
    import json
    import granchain
    rec = granchain.run(driven(drive, engine="reference", duration=3e-4), tmp_path / "run")
    assert rec.status == "ok"
    columns = json.loads((tmp_path / "run" / "scene.json").read_text())["units"]["columns"]
    for name in ("probes.npz", "snapshots.npz"):
        with np.load(tmp_path / "run" / name) as arrays:
            assert set(arrays.files) == set(columns[name]), name
    assert columns["probes.npz"]["contact_force"] == "N"
    drive_series = {k for k in columns["probes.npz"] if k.startswith("drive_")}
    assert drive_series == ({"drive_force"} if drive.column == "force"
                            else {"drive_displacement", "drive_velocity"})
