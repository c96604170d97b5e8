"""What a calibration refuses before anything runs, on one line naming the
option, the file or the field."""

import numpy as np
import pytest

from granchain.errors import InputError
from granchain.jobs import calibrate
from granchain.jobs.calibrate import data, example, model



@pytest.fixture
def scene(tmp_path):
    path = tmp_path / "setup.toml"
    path.write_text(example.SETUP)
    return path


def _csv(tmp_path, text):
    path = tmp_path / "traces.csv"
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, words", [
    ("t,force_10\n0,1\n1,2\n", "first column must be time"),
    ("time,force_10\n0,1\n0,2\n", "time must increase"),
    ("time,force_10\n0,1\n1,nan\n", "row 3 holds NaN"),
    ("time,pressure_10\n0,1\n1,2\n", "expected force_K"),
    ("time\n0\n1\n", "no sensor column"),
    ("time,force_10,force_10\n0,1,1\n1,2,2\n", "given twice"),
    ("time,force_10\n0,1\n1,x\n", "not a number"),
])
def test_bad_traces_are_refused_naming_the_file(tmp_path, text, words):
    with pytest.raises(InputError, match=words) as exc:
        data.read(_csv(tmp_path, text))
    assert exc.value.option == "data"


@pytest.mark.parametrize("fit, words", [
    ("young_modulus=100 m:300 GPa", "pressure"),
    ("colour=1:2", "fits one of the fields"),
    ("young_modulus=300 GPa:100 GPa", "LO below HI"),
    ("young_modulus", "PATH=LO:HI"),
])
def test_bad_fits_are_refused_naming_the_option(scene, fit, words):
    from granchain.inputs import documents
    with pytest.raises(InputError, match=words):
        model.parse_fit(fit, documents.read(scene, "scene"))


def test_a_sensor_the_scene_has_not_and_too_few_samples_are_refused(scene, tmp_path):
    t = np.linspace(0, 1e-4, 50)
    data.write(tmp_path / "a.csv", t, {"force_31": np.zeros(50)})
    with pytest.raises(InputError, match="sensor bead 31"):
        calibrate.prepare(scene, tmp_path / "a.csv", ["young_modulus=100 GPa:300 GPa"])
    data.write(tmp_path / "b.csv", t[:2], {"force_10": np.zeros(2)})
    with pytest.raises(InputError, match="cannot fit 3 unknowns"):
        calibrate.prepare(scene, tmp_path / "b.csv", ["young_modulus=100 GPa:300 GPa",
                                                      "dissipation_time=0 us:5 us"])


def test_a_bare_name_sets_every_segment_and_a_named_material_is_written_out(scene, tmp_path):
    from granchain.inputs import documents
    doc = documents.read(scene, "scene")
    p = model.parse_fit("young_modulus=100 GPa:300 GPa", doc)
    assert p.targets == ((("grains", 1), ("young_modulus", None)),) and p.lo == 1e11
    t = np.linspace(0, 1e-4, 50)
    data.write(tmp_path / "c.csv", t, {"force_10": np.zeros(50)})
    m = calibrate.prepare(scene, tmp_path / "c.csv", ["young_modulus=100 GPa:300 GPa"]).model
    seg = m.document([150e9])["grains"][0]
    assert "material" not in seg and seg["young_modulus"] == "150000000000.0 Pa"
    assert seg["poisson"] == 0.3 and seg["dissipation_time"] == "1 us"    # the file's own A kept


def test_noise_is_read_off_a_smooth_trace():
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 4000)
    y = np.exp(-((t - 0.5) / 0.05) ** 2) + 0.01 * rng.standard_normal(len(t))
    assert data.noise_rms(y) == pytest.approx(0.01, rel=0.05)


def test_the_command_refuses_on_one_line_before_anything_runs(granchain_cli, scene, tmp_path):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    ran = granchain_cli("calibrate", "--example", mine)           # never over a user's files
    assert ran.returncode == 2 and "--example" in ran.stderr and len(ran.stderr.splitlines()) == 1
    ran = granchain_cli("calibrate", "--scene", scene, "--fit", "young_modulus=1 GPa:2 GPa",
                        "--out", tmp_path / "out")
    assert ran.returncode == 2 and "--data" in ran.stderr and not (tmp_path / "out").exists()
