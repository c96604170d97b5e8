"""LAMMPS's measured rounding against its prediction, and a run that accepts
a precision beyond the tolerance (real LAMMPS)."""

import json

import pytest

from granchain import cli
from granchain.jobs import precision
from granchain.model import precision as prediction


def test_accepted_precision_reports_unresolved(tmp_path, capsys):
    """1000 grains at v_i = 1e-6 (~6 s): refused without --accept-precision,
    run with it, and its cross-check is unresolved, never passed."""
    args = ["run", "--grains", "1000", "--v-impulse", "1e-6", "--snapshots", "4", "--quiet",
            "--out", str(tmp_path / "run")]
    assert cli.main(args) == 2
    capsys.readouterr()
    assert cli.main(args + ["--accept-precision", "0.05", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    cc = doc["crosscheck"]
    assert doc["status"] == "ok" and cc["status"] == "unresolved"
    assert cc["accepted_precision"] == 0.05
    assert cc["tolerance"] < cc["predicted_resolution"] <= 0.05
    # what the run resolved is no worse than predicted: the peak estimate errs low
    assert cc["resolution"] <= cc["predicted_resolution"]


def test_prediction_bounds_a_measured_run(tmp_path):
    """3000 grains, v_i = 1e-6, 5000 steps (~4 s): LAMMPS's largest difference
    from the reference is below the floor (the floor is ROUNDING_GAIN = 2
    times the model, which measured 0.2 to 0.9 of the difference on short
    runs, precision.csv) and not far below it: within a factor 20, so the
    floor is a bound, not a blanket."""
    row = precision.measure_one(precision.scene_for(3000, 1e-6, 5000), tmp_path)
    assert row["reached"] >= 4
    assert row["measured"] <= row["predicted"]
    assert row["measured"] >= row["predicted"] / 20.0
    assert row["predicted"] == pytest.approx(prediction.ROUNDING_GAIN * row["model"])
