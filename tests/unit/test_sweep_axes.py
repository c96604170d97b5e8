"""A sweep's axes: their syntax, units, ranges, ``--set`` paths into a scene
file, refused values, whole numbers, and keys that depend on the inputs only."""

import json
from pathlib import Path

import numpy as np
import pytest

from granchain import Scene
from granchain.errors import InputError
from granchain.inputs.quantities import parse
from granchain.jobs import axes, sweep


def test_axis_syntax():
    assert axes.parse_axis("--p", "1.2,1.5,2.0") == [1.2, 1.5, 2.0]
    v = axes.parse_axis("--v-impulse", "1e-3:1e3:13")
    assert len(v) == 13 and v[0] == pytest.approx(1e-3) and v[-1] == pytest.approx(1e3)
    np.testing.assert_allclose(np.diff(np.log10(v)), 0.5)        # two per decade
    assert axes.parse_axis("--grains", "100:1000:3", integer=True) == [100, 316, 1000]
    assert axes.parse_axis("--p", "1.5") == [1.5]


@pytest.mark.parametrize("text", ["1,x", "1:2", "0:1:3", "1:2:2.5", "nan", ""])
def test_bad_axis_is_refused(text):
    with pytest.raises(InputError):
        axes.parse_axis("--p", text)


def test_whole_number_axes_are_not_rounded_silently():
    with pytest.raises(InputError, match="whole numbers"):
        axes.parse_axis("--grains", "80.6,120", integer=True)


def test_keys_depend_on_inputs_only():
    a, b = Scene(p=1.2), Scene(p=1.2)
    assert sweep.key(a) == sweep.key(b) != sweep.key(Scene(p=1.5))
    scenes = sweep.expand(Scene(grains=100), {"p": [1.2, 1.5], "v_impulse": [1e-3, 1.0]})
    assert len({sweep.key(s) for s in scenes}) == 4


SCENES = Path(__file__).resolve().parents[2] / "docs" / "scenes"


def test_axes_with_units_keep_their_unit_and_spacing():
    v = axes.parse_axis("--v-impulse", "0.05 m/s:2 m/s:12")
    assert len(v) == 12 and all(isinstance(x, str) for x in v)
    si = [parse("v", x, "velocity") for x in v]
    assert si[0] == pytest.approx(0.05) and si[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(np.diff(np.log(si)), np.log(40) / 11)
    assert parse("v", axes.parse_axis("--v-impulse", "50 mm/s:2 m/s:2")[1], "velocity") \
        == pytest.approx(2.0)                                  # in lo's unit, the same speed
    f = axes.parse_axis("--precompression", "0 N:10 N:5:lin")
    assert [parse("f", x, "force") for x in f] == pytest.approx([0, 2.5, 5, 7.5, 10])
    assert axes.parse_axis("--precompression", "0 N,1 N,10 N") == ["0 N", "1 N", "10 N"]
    assert axes.parse_axis("--p", "1:2:3:lin") == [1.0, 1.5, 2.0]


@pytest.mark.parametrize("text, words", [
    ("1 m/s:2:3", "both numbers or both quantities"),
    ("1 m/s:2 mm:3", "measure one thing"),
    ("0 N:10 N:5", "lo > 0"),
    ("1:2:3:cubic", "lo:hi:n:lin"),
    ("1 m/s:2 m/s:0", "whole number"),
])
def test_bad_ranges_are_refused_naming_why(text, words):
    with pytest.raises(InputError, match=words):
        axes.parse_axis("--v-impulse", text)


def test_set_paths_reach_the_scene_file_and_refuse_what_is_not_there():
    steps, values = axes.parse_set("grains[2].material=brass,aluminium")
    assert steps == (("grains", 2), ("material", None)) and values == ["brass", "aluminium"]
    doc = {"grains": [{"count": 1, "material": "steel"}, {"count": 1, "material": "steel"}]}
    edited = axes.apply(doc, steps, "brass", "dimer.toml")
    assert edited["grains"][1]["material"] == "brass" and doc["grains"][1]["material"] == "steel"
    with pytest.raises(InputError, match=r"has 2 \[\[grains\]\] entries, counted from 1"):
        axes.apply(doc, (("grains", 3), ("diameter", None)), "4 mm", "dimer.toml")
    with pytest.raises(InputError, match="no table striker"):
        axes.apply(doc, (("striker", None), ("velocity", None)), "1 m/s", "dimer.toml")
    for bad in ("grains[1].diameter", "=4 mm", "grains[x].diameter=4 mm"):
        with pytest.raises(InputError, match="--set"):
            axes.parse_set(bad)


def test_a_sweep_of_real_beads_builds_every_scene_in_si(granchain_cli, tmp_path, monkeypatch):
    from granchain.cli import options
    seen = {}
    real = options.sweep_from_args

    class Built(Exception):
        pass

    def keep(args):
        seen["scenes"] = real(args)
        raise Built                      # stop before anything runs
    monkeypatch.setattr("granchain.cli.commands.sweep_from_args", keep)
    with pytest.raises(Built):
        granchain_cli("sweep", "--scene", SCENES / "dimer.toml", "--set",
                      "grains[1].diameter=4 mm:8 mm:3:lin", "--set", "grains[1].material=brass,ptfe",
                      "--v-impulse", "0.1 m/s,0.2 m/s", "--out", tmp_path / "dimer")
    scenes = [prepared.scene for prepared in seen["scenes"]]     # each checked and planned
    assert len(scenes) == 12
    first = [s.inputs()["chain"]["segments"][0] for s in scenes]
    assert sorted({f["diameter_m"] for f in first}) == pytest.approx([0.004, 0.006, 0.008])
    assert {f["material"]["name"] for f in first} == {"brass", "ptfe"}
    assert {s.inputs()["v_impulse"] for s in scenes} == {0.1, 0.2}        # SI
    assert not (tmp_path / "dimer").exists()


@pytest.mark.parametrize("args, words", [
    (["--scene", SCENES / "steel.toml", "--v-impulse", "1 mm:2 mm:3"], "--v-impulse"),
    (["--scene", SCENES / "steel.toml", "--precompression", "1 m/s,2 m/s"], "--precompression"),
    (["--scene", SCENES / "dimer.toml", "--set", "grains[3].diameter=4 mm"], "grains[3]"),
    (["--scene", SCENES / "dimer.toml", "--set", "grains[1].diameter=4 m/s"], "grains[1].diameter"),
    (["--set", "grains[1].diameter=4 mm"], "give it with --scene"),
    (["--scene", SCENES / "steel.toml", "--v-impulse", "0.1 m/s,0.2 m/s", "--plot",
      "v_impulse:nothing"], "--plot"),
    (["--scene", SCENES / "steel.toml", "--plot", "v_impulse"], "X:Y or X:Y:BY"),
])
def test_a_wrong_axis_is_refused_on_one_line_before_anything_runs(granchain_cli, tmp_path, args, words):
    ran = granchain_cli("sweep", *args, "--out", tmp_path / "s")
    err = ran.stderr
    assert ran.returncode == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert "Traceback" not in err and not (tmp_path / "s").exists()


def test_the_index_names_nested_axes_by_path_and_records_si_units_once():
    from granchain.jobs import columns
    from granchain.cli.main import build_parser
    from granchain.cli.options import sweep_from_args
    args = build_parser().parse_args(["sweep", "--scene", str(SCENES / "dimer.toml"),
                                      "--set", "grains[1].diameter=4 mm,8 mm",
                                      "--precompression", "0 N,1 N", "--out", "x"])
    rows = [{"inputs": s.scene.inputs()} for s in sweep_from_args(args)]
    varying, units = columns.varying(rows)
    assert [name for _, name in varying] == ["chain.segments[1].diameter_m", "precompression_N"]
    assert units == {"chain.segments[1].diameter_m": "m", "precompression_N": "N"}
    values = {(columns.flatten(r["inputs"])["chain.segments[1].diameter_m"],
               r["inputs"]["precompression"]) for r in rows}
    assert values == {(0.004, 0.0), (0.004, 1.0), (0.008, 0.0), (0.008, 1.0)}
    # program-unit scenes keep their fields' names and record no units
    program = [{"inputs": Scene(p=p).inputs()} for p in (1.2, 1.5)]
    assert columns.varying(program) == ([("p", "p")], {})


def test_the_journal_keeps_a_scene_at_once_and_the_index_takes_it_in(tmp_path):
    from granchain.jobs import tasks
    from granchain.jobs.run import run as run_one
    out = tmp_path / "sweep"
    scene = Scene(grains=30, v_impulse=1e-2, engine="reference", probes=4, snapshots=2)
    key = sweep.key(scene)
    rec = run_one(scene, out / tasks.SCENES / key, plots=False)
    entry = sweep._entry(scene, key, rec, "computed")
    sweep.append_journal(out, [entry])
    with open(out / sweep.JOURNAL, "a") as fh:
        fh.write('{"key": "cut short by a ki')          # a kill mid-line
    assert len((out / sweep.JOURNAL).read_text().splitlines()) == 2
    assert not (out / sweep.INDEX_JSON).exists()          # the journal alone holds it
    sweep.write_index(out, [], {})                        # another sweep's compaction
    index = json.loads((out / sweep.INDEX_JSON).read_text())
    assert [r["key"] for r in index["scenes"]] == [key] and index["scenes"][0]["status"] == "ok"
    assert not (out / sweep.JOURNAL).exists()


def test_the_command_line_and_the_library_build_one_study():
    """``granchain sweep``'s options and ``granchain.sweep``'s keywords make the same
    study value (``jobs.study.Study``), and its axes are the options that take numbers."""
    from granchain.cli.main import build_parser
    from granchain.cli.options import OPTIONS, study_from_args
    from granchain.jobs.study import AXES, Study
    assert set(OPTIONS) == set(AXES)
    args = build_parser().parse_args(["sweep", "--out", "s", "--grains", "30", "--v-impulse", "0.1,0.2",
                                      "--engine", "reference", "--no-window"])
    cli = study_from_args(args)
    lib = Study.of(grains="30", v_impulse=[0.1, 0.2], engine="reference", window=False)
    assert dict(cli.fields) == dict(lib.fields) and cli.scene is None and cli.set == ()
    assert [p.scene for p in cli.scenes()] == [p.scene for p in lib.scenes()]
    assert [p.scene.v_impulse for p in lib.scenes()] == [0.1, 0.2]


def test_a_long_wait_for_the_scenes_plans_is_said_first(monkeypatch, granchain_cli, tmp_path):
    """A study of TOLD_PLANNING scenes or more says how many it checks and plans
    before it starts (each scene takes milliseconds, 10,000 about 25 s); a
    smaller one, or --quiet, says nothing."""
    from granchain.jobs import study
    monkeypatch.setattr(study, "TOLD_PLANNING", 3)
    told = []
    three = study.Study.of(grains="30", v_impulse=[0.1, 0.2, 0.3], engine="reference")
    assert len(three.scenes(told.append)) == 3
    assert told == ["checking and planning 3 scenes"]
    two = study.Study.of(grains="30", v_impulse=[0.1, 0.2], engine="reference")
    assert len(two.scenes(told.append)) == 2 and len(told) == 1
    monkeypatch.setattr(sweep, "run", lambda *a, **k: (_ for _ in ()).throw(KeyboardInterrupt))
    for quiet, said in ((False, "granchain: checking and planning 3 scenes\n"), (True, "")):
        res = granchain_cli("sweep", "--grains", "30", "--v-impulse", "0.1,0.2,0.3", "--engine",
                            "reference", *(["--quiet"] if quiet else []), "--out", str(tmp_path / "s"))
        assert res.returncode == 130
        assert res.stderr.startswith(said + "granchain: interrupted;"), res.stderr


@pytest.mark.parametrize("args, option", [
    (["run", "--mass", "2 g", "--diameter", "8 mm", "--eta", "9**9**9 N/m^1.5"], "--eta"),
    (["sweep", "--material", "steel", "--diameter", "8 mm", "--v-impulse", "9**9**9 m/s,1 m/s"],
     "--v-impulse"),
    (["sweep", "--material", "steel", "--diameter", "8 mm", "--v-impulse", "1 m/s:9^9^9 m/s:3"],
     "--v-impulse"),
], ids=["eta", "an-axis-value", "a-range-end"])
def test_a_tower_of_integer_powers_is_refused_at_once(args, option, tmp_path):
    """pint raises integers to integer powers exactly: read as written, 9**9**9 would
    build an integer of 370 million digits (minutes, in one C call) before any check.
    Every text with a unit is read with its exponents as floats
    (``inputs.quantities.quantity``). The command runs in a process of its own, so
    that the timeout can end it."""
    import subprocess
    import sys
    res = subprocess.run([sys.executable, "-m", "granchain", *args, "--out", str(tmp_path / "out")],
                         capture_output=True, text=True, timeout=30)
    assert res.returncode == 2 and res.stderr.startswith(f"granchain: {option}: got "), res.stderr
    assert res.stderr.count("\n") == 1 and not (tmp_path / "out").exists()
