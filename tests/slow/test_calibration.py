"""Calibration against traces the engine itself made, with known parameters
and noise: the parameters recovered, their errors covering the truth, a
degenerate pair called so, a late trigger found, a far start converging, and
the command end to end with the best model in LAMMPS."""

import json
import subprocess
import sys

import numpy as np
import pytest

from granchain.jobs import calibrate
from granchain.jobs.calibrate import data, example, fit

TRUTH_E, TRUTH_A = example.TRUTH


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    folder = example.make(tmp_path_factory.mktemp("example"))
    return folder


def test_the_example_is_recovered_with_errors_the_profile_confirms(setup, tmp_path):
    s = calibrate.calibrate(setup / "setup.toml", setup / "traces.csv", list(example.FITS),
                            tmp_path / "cal", lammps=False)
    e, a, t0 = (s["parameters"]["young_modulus"], s["parameters"]["dissipation_time"],
                s["time_offset"])
    # 1 % noise on two sensors of 2000 samples: the modulus to 0.5 %, A to 5 % asked
    assert abs(e["value"] / TRUTH_E - 1) < 5e-3 and abs(a["value"] / TRUTH_A - 1) < 0.05
    # and within the errors the fit gives (3 sigma: one draw)
    for p, truth in ((e, TRUTH_E), (a, TRUTH_A), (t0, example.SHIFT_S)):
        assert abs(p["value"] - truth) < 3 * p["stderr"], (p, truth)
    # the trigger 20 us late is found, to its error
    assert t0["value"] == pytest.approx(example.SHIFT_S, abs=3 * t0["stderr"])
    assert s["chi2_per_dof"] == pytest.approx(1.0, abs=0.1)        # the noise is what it says
    assert s["profile"]["confirms_error"] and s["trust"] == []
    # the engine's error, by a refit at a tenth of its tolerance, well below the errors
    assert all(r < 0.5 for r in s["engine"]["shift_over_stderr"].values())
    assert s["residual_rms"]["force_10"] == pytest.approx(s["noise_rms"]["force_10"], rel=0.05)
    assert (tmp_path / "cal" / "fit.png").stat().st_size > 10_000
    assert s["engine_runs"] > 10 and s["timings"]["seconds_per_run"] < 1.0


def test_two_sigma_intervals_cover_the_truth_over_twenty_noise_draws(setup):
    traces = data.read(setup / "traces.csv")
    model = calibrate.prepare(setup / "setup.toml", setup / "traces.csv",
                              list(example.FITS)).model
    model.settle(np.array(example.TRUTH))
    clean = model.predict(np.array(example.TRUTH), example.SHIFT_S)
    truth = np.array([*example.TRUTH, example.SHIFT_S])
    rng = np.random.default_rng(2024)
    inside = np.zeros(3, int)
    for _ in range(20):
        noisy = tuple(data.Sensor(s.kind, s.bead, clean[s.name] + example.NOISE * np.max(
            np.abs(clean[s.name])) * rng.standard_normal(len(traces.time))) for s in traces.sensors)
        model.traces = data.Traces(traces.path, traces.time, noisy)
        problem = fit.Problem(model)
        fitted = fit.analyse(problem, fit.solve(problem, truth))
        inside += np.abs(fitted.values - truth) <= 2 * fitted.stderr
    assert np.all(inside >= 18), inside          # 95 % intervals: 18 of 20 at least


def test_a_modulus_and_a_density_seen_only_through_their_ratio_are_called_so(tmp_path):
    scene = tmp_path / "impulse.toml"
    scene.write_text(example.SETUP.replace("[striker]\ndiameter = \"8 mm\"\nmaterial = \"steel\"\n"
                                           "velocity", "[impulse]\nvelocity"))
    fits = ["young_modulus=100 GPa:300 GPa", "density=5000 kg/m^3:10000 kg/m^3"]
    t = np.linspace(0.0, example.SPAN_S, example.SAMPLES)
    # velocities under an impulse: the dynamics depend on eta / m alone
    traces = example.synthesize(scene, fits, (TRUTH_E, 7850.0), example.SENSORS, t,
                                example.SHIFT_S, example.NOISE, 3, kind="velocity")
    data.write(tmp_path / "v.csv", t, traces)
    s = calibrate.calibrate(scene, tmp_path / "v.csv", fits, tmp_path / "cal", lammps=False)
    for name in ("young_modulus", "density"):
        assert not s["parameters"][name]["determined"] and s["parameters"][name]["value"] is None
    assert any("young_modulus" in line and "density" in line for line in s["trust"])
    assert s["time_offset"]["determined"]


def test_a_start_forty_percent_off_reaches_the_same_optimum(setup):
    model = calibrate.prepare(setup / "setup.toml", setup / "traces.csv",
                              list(example.FITS)).model
    _, _, middle = calibrate.fit_model(model)
    far = calibrate.prepare(setup / "setup.toml", setup / "traces.csv", list(example.FITS),
                            start={"young_modulus": 0.6 * TRUTH_E}).model
    _, _, other = calibrate.fit_model(far, calibrate.prepare(
        setup / "setup.toml", setup / "traces.csv", list(example.FITS),
        start={"young_modulus": 0.6 * TRUTH_E}).start)
    assert np.all(np.abs(other.values - middle.values) < 0.05 * middle.stderr)


def test_the_command_fits_and_reruns_the_best_model_in_lammps(setup, tmp_path):
    out = tmp_path / "cal"
    res = subprocess.run([sys.executable, "-m", "granchain", "calibrate", "--scene",
                          str(setup / "setup.toml"), "--data", str(setup / "traces.csv"),
                          *[a for f in example.FITS for a in ("--fit", f)], "--out", str(out),
                          "--quiet"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "young_modulus = " in res.stdout
    summary = json.loads((out / "calibration.json").read_text())
    assert summary["best_run"]["status"] == "ok"
    assert summary["best_run"]["crosscheck"]["status"] == "passed"
    assert (out / "best" / "record.json").exists()
    bad = subprocess.run([sys.executable, "-m", "granchain", "calibrate", "--scene",
                          str(setup / "setup.toml"), "--data", str(setup / "traces.csv"),
                          "--fit", "young_modulus=1 m:2 m", "--out", str(tmp_path / "x")],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
    assert "--fit" in bad.stderr and not (tmp_path / "x").exists()
