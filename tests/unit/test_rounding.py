"""LAMMPS's rounding: the floor's model, the peak estimate, and the refusal of
runs whose cross-check could not fail (no LAMMPS here)."""


import numpy as np
import pytest

from granchain import Scene, cli, plan, run
from granchain.analysis import crosscheck
from granchain.engines.trajectory import Trajectory
from granchain.errors import InputError
from granchain.jobs import paper
from granchain.model.precision import peak_estimate, smallest_peak
from granchain.record import RunRecord
from granchain.model import layout as layouts
from granchain.model import precision

BRIEF = dict(grains=10_000, v_impulse=1e-5)   # a new user's long, weak chain


def test_rms_ulp_is_the_spacing_of_a_constant_coordinate():
    assert precision.rms_ulp(np.full(7, 600.0)) == np.spacing(600.0)
    # centred coordinates round less than coordinates from the top, by a binade or more
    z = np.linspace(0.0, 1000.0, 1001)
    assert precision.rms_ulp(z - 500.0) <= 0.51 * precision.rms_ulp(z)   # half: one binade


def test_compact_types_keep_second_neighbours_apart():
    """Grains K - 1 apart are at least (K - 1)(D0' - max_overlap) apart; that must
    exceed the cutoff plus skin (D0' + skin), the layout's safety argument."""
    c, k = layouts.COMPACT_DIAMETER, layouts.COMPACT_TYPES
    assert (k - 1) * (c - 1.0) > c + layouts.COMPACT_SKIN
    assert (k - 2) * (c - 1.0) <= c + layouts.COMPACT_SKIN + 1e-12   # and no more types than that


@pytest.mark.parametrize("p, h, measured", [
    # the reference's leading peak over v_i at the deepest probe (model.plan's comment)
    (1.0, 851, 0.112), (1.2, 839, 0.131), (1.5, 826, 0.150), (1.5, 2495, 0.1127),
    (2.0, 810, 0.160), (3.0, 791, 0.153), (10.0, 756, 0.119)])
def test_peak_estimate_stays_below_the_reference(p, h, measured):
    """The estimate errs low (the predicted error high), but within 25 %."""
    est = float(peak_estimate(1.0, p, h))
    assert 0.75 * measured <= est <= measured


def test_smallest_peak_is_the_deepest_probes():
    pl = plan(Scene())
    assert smallest_peak(pl) == pytest.approx(float(peak_estimate(1e-3, 1.5, 2495)))
    assert smallest_peak(plan(Scene(v_impulse=0.0))) is None


def test_default_scene_is_resolved():
    """The default chain's floor over its weakest probe stays below LAMMPS's share."""
    pl = plan(Scene())
    assert precision.predicted_resolution(pl, layouts.layout(pl)) < pl.budget.crosscheck_tolerance
    assert precision.check(pl, layouts.layout(pl)) is not None


def test_long_weak_chain_is_refused_with_the_ways_out():
    pl = plan(Scene(**BRIEF))
    lay = layouts.layout(pl)
    predicted = precision.predicted_resolution(pl, lay)
    assert predicted > 1e3 * pl.budget.crosscheck_tolerance
    with pytest.raises(InputError) as err:
        precision.check(pl, lay)
    text = err.value.allowed
    for way in ("engine=reference", "tolerance=", "shorter chain", "accept_precision="):
        assert way in text
    # the advised precision suffices, a smaller one does not
    advised = float(text.split("accept_precision=")[1].split()[0])
    assert precision.check(pl, lay, advised) == pytest.approx(predicted)
    with pytest.raises(InputError):
        precision.check(pl, lay, 0.5 * predicted)
    # the reference alone has no rounding to refuse
    ref = plan(Scene(**BRIEF, engine="reference"))
    assert precision.check(ref, layouts.layout(ref)) is None


def test_library_run_refuses_before_writing(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(InputError, match="engine=reference"):
        run(Scene(**BRIEF), out=out)
    assert not out.exists() and not list(tmp_path.iterdir())
    with pytest.raises(InputError, match="accept_precision"):
        run(Scene(**BRIEF), out=out, accept_precision=-1.0)


def test_cli_refuses_in_one_line(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["run", "--grains", "10000", "--v-impulse", "1e-5", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1 and "Traceback" not in err
    for way in ("--engine reference", "--tolerance", "shorter chain", "--grains",
                "--accept-precision"):
        assert way in err
    # too small an accepted precision is refused the same way
    assert cli.main(["run", "--grains", "10000", "--v-impulse", "1e-5", "--out", str(out),
                     "--accept-precision", "1e-3"]) == 2
    assert "more than the accepted" in capsys.readouterr().err


def test_sweep_refuses_an_unresolvable_scene(tmp_path, capsys):
    code = cli.main(["sweep", "--grains", "1000,10000", "--v-impulse", "1e-5",
                     "--out", str(tmp_path / "sw")])
    assert code == 2 and "--engine reference" in capsys.readouterr().err


def _traj(v):
    t = np.arange(len(v), dtype=float)
    return Trajectory(time=t, grain=np.array([1]), velocity=v[:, None],
                      displacement=np.zeros((len(v), 1)), force=np.zeros((len(v), 1)),
                      snapshot_time=np.zeros(0), snapshot_velocity=np.zeros((0, 1)))


def test_a_check_whose_floor_exceeds_its_tolerance_is_unresolved():
    v = 1e-6 * np.sin(np.linspace(0, 3, 50))
    same = crosscheck.compare(_traj(v + 1e-12), _traj(v), 1e-6, 3.5e-5, noise_floor=1e-10)
    assert same["status"] == "unresolved" and same["resolution"] > 3.5e-5
    resolved = crosscheck.compare(_traj(v + 1e-12), _traj(v), 1e-6, 3.5e-5, noise_floor=1e-12)
    assert resolved["status"] == "passed"
    off = crosscheck.compare(_traj(v + 1e-9), _traj(v), 1e-6, 3.5e-5, noise_floor=1e-10)
    assert off["status"] == "failed"      # an unresolved check can still fail


def test_record_knows_the_crosscheck_statuses():
    base = dict(out=None, inputs={}, derived={})
    assert not RunRecord(status="ok", crosscheck={"status": "unresolved"}, **base).resolved
    assert RunRecord(status="ok", crosscheck={"status": "passed"}, **base).resolved
    with pytest.raises(ValueError):
        RunRecord(status="ok", crosscheck={"status": "fine"}, **base)
    with pytest.raises(ValueError):
        RunRecord(status="crosscheck_failed", crosscheck={"status": "unresolved"}, **base)


@pytest.mark.parametrize("figures", [paper.FULL, paper.QUICK], ids=["full", "quick"])
def test_no_canonical_scene_is_refused(figures):
    """reproduce never stops on a refusal: every LAMMPS scene is predicted
    resolved; the full plan's p = 1.1, v_i = 1e-3 runs with the reference alone
    (predicted 3.8e-5 against 3.5e-5)."""
    alone = []
    for s in figures.scenes():
        pl = plan(s)
        lay = layouts.layout(pl)
        if s.engine == "reference":
            alone.append((s.p, s.v_impulse))
            assert precision.predicted_resolution(pl, lay) > pl.budget.crosscheck_tolerance
        else:
            precision.check(pl, lay)
    assert alone == ([(1.1, 1e-3)] if figures is paper.FULL else [])
