"""A calibration's example data set, made by the project: a struck chain of
30 damped steel beads with two force sensors, its traces computed by the
reference engine at parameters it records, and noise added.

``make(folder)`` writes ``setup.toml`` (the chain, as the experimenter knows
it), ``traces.csv`` (two force sensors, 2000 samples, triggered ``SHIFT_S``
late, with Gaussian noise of ``NOISE`` of each trace's peak) and
``truth.json`` (what made them). The traces are computed at a hundredth of
the model's tolerance, so that the engine's discretisation is not hidden in
the fit (docs/calibration.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import data as traces_io, model as models
from ... import store

SETUP = """\
# 30 steel beads of 8 mm, horizontal, struck at the top by a steel bead of
# 8 mm at 0.5 m/s; the contacts are viscoelastic (dissipation time A). The
# modulus and A are what a calibration fits.
gravity = 0

[[grains]]
count = 30
diameter = "8 mm"
material = "steel"
dissipation_time = "1 us"

[striker]
diameter = "8 mm"
material = "steel"
velocity = "0.5 m/s"
"""
FITS = ("young_modulus=100 GPa:300 GPa", "dissipation_time=0 us:5 us")
TRUTH = (207e9, 1.0e-6)      # steel's modulus and the file's A, in SI
SENSORS = (10, 20)
SAMPLES = 2000
SPAN_S = 450e-6
SHIFT_S = 20e-6              # the data's trigger, after the striker's contact
NOISE = 0.01                 # of each trace's peak
FILES = ("setup.toml", "traces.csv", "truth.json")


def synthesize(scene, fits, truth, sensors, time, shift: float, noise: float, seed: int,
               kind: str = "force") -> dict:
    """Each sensor's trace at ``time`` for the parameters ``truth`` (SI) and a
    trigger ``shift``, with Gaussian noise of ``noise`` of its peak, by name."""
    doc = models.documents.read(Path(scene), "scene")
    parameters = [models.parse_fit(f, doc) for f in fits]
    blank = traces_io.Traces(Path(scene), np.asarray(time, float), tuple(
        traces_io.Sensor(kind, b, np.zeros(len(time))) for b in sensors))
    model = models.Model(scene, blank, parameters, time_offset=True,
                         tolerance=models.TOLERANCE / 100.0)
    model.settle(truth)
    clean = model.predict(truth, shift)
    rng = np.random.default_rng(seed)
    return {k: v + noise * float(np.max(np.abs(v))) * rng.standard_normal(len(v))
            for k, v in clean.items()}


def make(folder, seed: int = 1) -> Path:
    """The example data set in ``folder`` (see the module)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    store.write_atomic(folder / "setup.toml", SETUP)
    time = np.linspace(0.0, SPAN_S, SAMPLES)
    traces = synthesize(folder / "setup.toml", FITS, TRUTH, SENSORS, time, SHIFT_S, NOISE, seed)
    traces_io.write(folder / "traces.csv", time, traces)
    store.write_json(folder / "truth.json", {
        "parameters": {f.partition("=")[0]: {"value": v, "unit": u}
                       for f, v, u in zip(FITS, TRUTH, ("Pa", "s"))},
        "time_offset": {"value": SHIFT_S, "unit": "s"}, "noise": NOISE, "seed": seed,
        "sensors": [f"force_{b}" for b in SENSORS], "samples": SAMPLES})
    return folder
