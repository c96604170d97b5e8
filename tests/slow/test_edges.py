"""The weakest impulse (at LAMMPS's rounding floor) and 1e5 grains: what the
cross-check can and cannot resolve there."""

import json

import numpy as np
import pytest

from granchain.analysis import fits, observables
from granchain.errors import InputError
from granchain.model import layout as layouts
from granchain.model import precision
from granchain.model.plan import plan
from granchain.model.scene import Scene

from spied_run import run


@pytest.fixture(scope="module")
def weakest(tmp_path_factory):
    """1000 grains at v_i = 1e-6 and at 1e-3, the same chain otherwise (~8 s)."""
    folder = tmp_path_factory.mktemp("weakest")
    runs = {}
    for v in (1e-6, 1e-3):
        pl = plan(Scene(grains=1000, v_impulse=v))
        # v_i = 1e-6 is beyond the tolerance's resolution: run only as accepted
        runs[v] = (pl, *run(pl, folder / f"v{v:g}", accept_precision=0.05 if v < 1e-3 else None))
    return runs


def test_weakest_impulse_is_resolved_to_the_rounding_floor(weakest):
    """v_i = 1e-6, 1000 grains: what precision is still meaningful.

    LAMMPS differs from the reference by at most 1.55e-10 in velocity, the
    same absolute figure as at v_i = 1e-3 (1.54e-10): it is LAMMPS's rounding
    of coordinates (up to 154 here), independent of the impulse, not physics.
    The smallest probe peak is 1.5e-7, so relative differences reach 8.1e-4
    (against 6.2e-7 at v_i = 1e-3). The cross-check's floor for this chain,
    rounding_floor = 8.9e-10, puts its resolution at 5.9e-3 of the weakest
    probe's peak; the fixed floor of 1e-10 alone is exceeded, so the run
    passes only when judged at the chain's own floor.

    Meaningful precision at v_i = 1e-6: peak velocities to ~1e-3 relative
    (LAMMPS and reference peaks agree to 1.3e-4, the floor bounds 6e-3);
    fitted exponents to ~1e-4 (LAMMPS against reference: velocity 1.3e-6,
    displacement 3e-7, speed 1.3e-5, rise time 1.1e-4), far below the fits'
    own errors (stderr 7.5e-4, systematic 1.8e-3): the exponents at 1e-6 are
    as good as at 1e-3.
    """
    pl, rec, lmp, ref = weakest[1e-6]
    floor = precision.rounding_floor(pl, layouts.layout(pl))
    check = json.loads((rec.out / "crosscheck.json").read_text())
    # the floor exceeds the tolerance at the weakest probe: unresolved, never passed
    assert check["status"] == "unresolved" and check["noise_floor"] == pytest.approx(floor)
    reached = [p for p in check["probes"] if p["reached"]]
    assert len(reached) == len(pl.schedule.probe_grains)
    dv = max(p["max_abs_dv"] for p in reached)
    # the whole difference is the floor's: the relative tolerance adds 3.5e-5 of 1.5e-7
    assert dv <= floor
    smallest = min(p["max_abs_v"] for p in reached)
    assert check["resolution"] == pytest.approx(floor / smallest)
    assert check["max_rel_velocity_diff"] <= check["resolution"] + pl.budget.crosscheck_tolerance
    assert check["resolution"] <= 1e-2          # 1% still resolved at the weakest probe
    # absolute, not relative: 1000 times the impulse leaves the difference as it was
    # (1.55e-10 against 1.54e-10; a relative error would grow 1000 times)
    strong = json.loads((weakest[1e-3][1].out / "crosscheck.json").read_text())
    dv_strong = max(p["max_abs_dv"] for p in strong["probes"] if p["reached"])
    assert 1.0 / 3.0 <= dv / dv_strong <= 3.0


def test_weakest_impulse_exponents(weakest):
    """The exponents at v_i = 1e-6 against the reference's and against v_i = 1e-3.

    A velocity error of at most the floor f moves log v_peak at probe i by
    f / v_i at most, and the fitted slope by sum |x_i - x_mean| f / v_i / Sxx
    (x = ln h): 3.8e-3 here; measured 1.3e-6. In the weak regime the exponents
    do not depend on the impulse but for the nonlinear correction, of the order
    of the dynamic strain over the static one at the fit's start: 4.2e-3 at
    v_i = 1e-3. Measured differences between the two impulses (LAMMPS): 5.9e-5
    (velocity), 5.5e-5 (displacement), 1.0e-5 (speed), 4.9e-5 (rise time),
    1.7e-4 (width), all below the fits' own stderr.
    """
    pl, rec, lmp, ref = weakest[1e-6]
    floor = precision.rounding_floor(pl, layouts.layout(pl))
    peaks = observables.measure_probes(ref.time, ref.grain, ref.velocity, ref.displacement,
                                       pl.scene.v_impulse)
    ref_fit = fits.fit_peaks(peaks, pl)["velocity"]
    lo, hi = fits.default_range(pl)
    used = (peaks.depth >= lo) & (peaks.depth <= hi) & np.isfinite(peaks.v_peak)
    x = np.log(peaks.depth[used])
    slope_bound = float(np.sum(np.abs(x - x.mean()) * floor / peaks.v_peak[used])
                        / np.sum((x - x.mean()) ** 2))
    lammps_fit = rec.exponents["velocity"]
    assert abs(lammps_fit["exponent"] - ref_fit["exponent"]) <= slope_bound
    pl3, rec3, _, _ = weakest[1e-3]
    nonlinear = (pl3.bounds.dynamic_overlap
                 / float(pl3.statics.overlaps[int(pl3.schedule.fit_from) - 1]))
    for q, fit in rec.exponents.items():
        other = rec3.exponents[q]
        assert fit is not None and other is not None, q
        assert abs(fit["exponent"] - other["exponent"]) <= nonlinear, q


def test_hundred_thousand_grains(tmp_path):
    """1e5 grains, the signal followed to grain 100 (duration 1, 2317 steps),
    4 snapshots. Measured (two shared cores, the engines at once): LAMMPS
    13-15 s (3-4 ms a step), the reference 4-6 s, total 15-17 s; peak memory
    235 MB alone, 303 MB as the last test of this file (the figure is the whole
    process's). LAMMPS is within 1.0e-7 of the reference in velocity, its
    rounding on coordinates up to 3.3e5 (rounding_floor 2.6e-7, resolution
    8.4e-3 at the weakest reached probe; 2.6e-3 relative measured); the fixed
    floor of 1e-10 would fail it.

    Costs that grow with the chain: both engines integrate only the grains
    the window holds (model.window), up to the signal's depth here; each
    whole-chain snapshot is a 5 MB text dump, written by LAMMPS and read back
    through MDAnalysis (the default 32, 23 distinct here, added 12 s and 130 MB
    on disk); the deck is 14 MB (a 181k-knot table) and builds in 0.5 s.
    """
    s = Scene(grains=100_000, depth=100, duration=1.0, snapshots=4)
    pl = plan(s)
    with pytest.raises(InputError, match="engine=reference"):
        run(pl, tmp_path / "refused")             # the floor is beyond the tolerance
    rec, lmp, ref = run(pl, tmp_path / "big", accept_precision=1e-3)
    cc = rec.crosscheck
    # the run ends before the deepest probe's peak passes: probes the front reached
    # record less than their peaks, so the measured resolution is coarser still
    assert cc["status"] == "unresolved"
    assert cc["predicted_resolution"] > cc["tolerance"] and cc["resolution"] > cc["tolerance"]
    scene_json = json.loads((rec.out / "scene.json").read_text())
    timings = scene_json["timings"]
    for key in ("engine_s", "reference_s", "total_s", "peak_memory_mb"):
        assert timings[key] > 0.0, key
    assert timings["total_s"] >= max(timings["engine_s"], timings["reference_s"])
    assert scene_json["inputs"]["grains"] == 100_000
    assert lmp.snapshot_velocity.shape[1] == 100_000
    print(f"\n1e5 grains, {pl.steps} steps: LAMMPS {timings['engine_s']:.1f} s, reference "
          f"{timings['reference_s']:.1f} s, total {timings['total_s']:.1f} s, peak memory "
          f"{timings['peak_memory_mb']:.0f} MB; cross-check {cc['max_rel_velocity_diff']:.2g}")
