"""Bad input, broken dumps and a LAMMPS that dies mid-run.

Every CLI option and scene field is checked before any engine starts: a bad
value is one line on stderr naming the option, the value and what is allowed,
exit status 2, no traceback, nothing written. A dump that is truncated,
garbled or missing is an ``EngineError`` with a clear one-line message; a
LAMMPS that stops mid-run gives a run record with status ``engine_error`` and
a one-line message, and the earlier results stay as they were.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granchain import Scene, cli, plan
from granchain.errors import EngineError, StabilityError
from granchain.jobs import run as pipeline
from granchain.record import RunRecord
from granchain.engines import registry
from granchain.engines.lammps import deck, engine
from granchain.engines.lammps import dumps
from granchain.engines.lammps import names
from granchain.engines.lammps import style

ROOT = os.geteuid() == 0     # root ignores permission bits


def granchain(*args, cwd):
    return subprocess.run([sys.executable, "-m", "granchain", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


def tree(root: Path) -> dict:
    """Every path under ``root``, relative, with its bytes (None for a folder)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}


# -- what a case finds in its folder before granchain runs; each returns --out --

def _fresh(tmp):
    return tmp / "out"


def _a_file(tmp):
    (tmp / "notes.txt").write_text("not a folder\n")
    return tmp / "notes.txt"


def _under_a_file(tmp):
    # nobody, root included, can make a folder inside a regular file
    (tmp / "notes.txt").write_text("not a folder\n")
    return tmp / "notes.txt" / "out"


def _read_only_parent(tmp):
    (tmp / "locked").mkdir()
    (tmp / "locked").chmod(0o500)
    return tmp / "locked" / "out"


def _foreign(tmp):
    (tmp / "thesis").mkdir()
    (tmp / "thesis" / "chapter1.tex").write_text("years of work\n")
    return tmp / "thesis"


def _foreign_decks(tmp):
    (tmp / "decks" / "weak").mkdir(parents=True)
    (tmp / "decks" / "weak" / "notes.txt").write_text("mine\n")
    return tmp / "out"


# (command and options, with OUT for the out folder and TMP for the test's folder;
#  the option named, the offending value as printed, words of what is allowed; setup)
CASES = [
    # numbers that are no numbers, or not finite
    pytest.param(["run", "--p", "abc"], "--p", "'abc'", "expected a number", _fresh,
                 id="non-number"),
    pytest.param(["run", "--grains", ""], "--grains", "''", "expected a number", _fresh,
                 id="empty-number"),
    pytest.param(["deck", "--eta", "5e3x"], "--eta", "'5e3x'", "expected a number", _fresh,
                 id="deck-non-number"),
    pytest.param(["run", "--p", "nan"], "--p", "nan", "expected a finite number", _fresh,
                 id="nan"),
    pytest.param(["run", "--v-impulse", "inf"], "--v-impulse", "inf", "expected a finite number",
                 _fresh, id="inf"),
    pytest.param(["run", "--p", "-inf"], "--p", "-inf", "expected a finite number", _fresh,
                 id="minus-inf"),
    pytest.param(["run", "--mass", "1e400"], "--mass", "'1e400'", "magnitude below", _fresh,
                 id="number-beyond-double"),
    pytest.param(["run", "--mass", "1e-320"], "--mass", "1e-320", "magnitude from 1e-100",
                 _fresh, id="magnitude-out-of-range"),
    # sizes
    pytest.param(["run", "--diameter", "0"], "--diameter", "got 0", "expected a number > 0",
                 _fresh, id="zero-size"),
    pytest.param(["run", "--mass", "-2"], "--mass", "got -2", "expected a number > 0", _fresh,
                 id="negative-size"),
    pytest.param(["run", "--grains", "0"], "--grains", "got 0", "expected a number > 0", _fresh,
                 id="zero-grains"),
    pytest.param(["run", "--grains", "-5"], "--grains", "got -5", "expected a number > 0", _fresh,
                 id="negative-grains"),
    pytest.param(["run", "--grains", "2.5"], "--grains", "2.5", "expected a whole number", _fresh,
                 id="non-integer-grains"),
    pytest.param(["run", "--grains", "2000000"], "--grains", "2000000", "at most 1000000", _fresh,
                 id="too-many-grains"),
    pytest.param(["run", "--grains", "auto"], "--grains", "'auto'", "needs a depth", _fresh,
                 id="auto-grains-without-depth"),
    # the contact law
    pytest.param(["run", "--p", "0"], "--p", "got 0", "expected a number > 0", _fresh,
                 id="p-zero"),
    pytest.param(["run", "--p", "-1.5"], "--p", "-1.5", "expected a number > 0", _fresh,
                 id="p-negative"),
    pytest.param(["run", "--p", "0.5"], "--p", "0.5", "expected 1 <= p <= 10", _fresh,
                 id="p-below-1"),
    # engine and table
    pytest.param(["run", "--engine", "gromacs"], "--engine", "'gromacs'",
                 "choose from 'lammps', 'reference'", _fresh, id="unknown-engine"),
    pytest.param(["run", "--table-style", "cubic"], "--table-style", "'cubic'",
                 "choose from 'spline', 'linear'", _fresh, id="unknown-table-style"),
    pytest.param(["run", "--table-points", "10"], "--table-points", "10", "expected 100 to 5000000",
                 _fresh, id="table-too-short"),
    # time stepping and run length
    pytest.param(["run", "--grains", "200", "--timestep", "0.5"], "--timestep", "0.5",
                 "must be below the stability limit", _fresh, id="timestep-too-large"),
    pytest.param(["run", "--timestep", "-1e-3"], "--timestep", "-0.001", "expected a number > 0",
                 _fresh, id="timestep-negative"),
    pytest.param(["run", "--duration", "1e12"], "--duration", "1000000000000.0", "at most 1e+09",
                 _fresh, id="run-too-long"),
    pytest.param(["run", "--p", "9.99", "--eta", "1e-100", "--mass", "1e100", "--diameter",
                  "1e100", "--gravity", "1e100", "--v-impulse", "0", "--grains", "5"],
                 "--eta", "1e-100", "no finite run", _fresh, id="inputs-with-no-finite-run"),
    # gravity and impulse
    pytest.param(["run", "--gravity", "-1"], "--gravity", "got -1", "expected a number >= 0",
                 _fresh, id="negative-gravity"),
    pytest.param(["run", "--gravity", "-1e-3"], "--gravity", "-0.001", "expected a number >= 0",
                 _fresh, id="negative-gravity-exponent-form"),
    pytest.param(["run", "--v-impulse", "1e6"], "--v-impulse", "1000000",
                 "beyond the model's validity", _fresh, id="impulse-beyond-the-model"),
    # error budget and sampling
    pytest.param(["run", "--tolerance", "0.5"], "--tolerance", "0.5", "expected 1e-9 to 0.1",
                 _fresh, id="tolerance-out-of-range"),
    pytest.param(["run", "--samples-per-period", "2"], "--samples-per-period", "got 2",
                 "expected 4 to 10000", _fresh, id="samples-per-period-too-small"),
    # where to look
    pytest.param(["run", "--grains", "100", "--depth", "500"], "--depth", "500",
                 "expected at most grains = 100", _fresh, id="depth-beyond-grains"),
    pytest.param(["run", "--grains", "100", "--depth", "99"], "--depth", "99",
                 "the floor's reflection reaches it", _fresh, id="depth-beyond-the-echo"),
    pytest.param(["run", "--probes", "2"], "--probes", "got 2", "expected at least 4", _fresh,
                 id="probes-too-few"),
    pytest.param(["run", "--snapshots", "20000"], "--snapshots", "20000", "expected at most 10000",
                 _fresh, id="snapshots-too-many"),
    pytest.param(["run", "--bogus", "1"], "--bogus", "1", "unrecognized arguments", _fresh,
                 id="unknown-option"),
    # the output folder
    pytest.param(["deck", "--grains", "10"], "--out", "notes.txt", "expected a folder, and this is a file",
                 _a_file, id="out-is-a-file"),
    pytest.param(["run", "--grains", "10"], "--out", "notes.txt/out", "cannot create its parent folder",
                 _under_a_file, id="out-under-a-file"),
    pytest.param(["run", "--grains", "10"], "--out", "locked/out", "its parent folder is not writable",
                 _read_only_parent, id="out-parent-read-only",
                 marks=pytest.mark.skipif(ROOT, reason="root writes into read-only folders; "
                                                       "out-under-a-file covers this as root")),
    pytest.param(["run", "--grains", "10", "--engine", "reference"], "--out", "thesis",
                 "holds files granchain did not write", _foreign, id="out-not-written-by-granchain"),
    pytest.param(["deck", "--grains", "10"], "--out", "thesis", "holds files granchain did not write",
                 _foreign, id="deck-out-not-written-by-granchain"),
    pytest.param(["sweep", "--grains", "100"], "--out", "thesis", "is no sweep folder", _foreign,
                 id="sweep-out-not-a-sweep-folder"),
    pytest.param(["run", "--grains", "10", "--out", ""], "--out", "''", "expected a folder name",
                 _fresh, id="out-empty"),
    # sweeps: the axes and --jobs
    pytest.param(["sweep", "--grains", "100", "--jobs", "0"], "--jobs", "got 0",
                 "expected a whole number >= 1", _fresh, id="sweep-jobs-zero"),
    pytest.param(["sweep", "--grains", "100", "--jobs", "1.5"], "--jobs", "1.5",
                 "expected a whole number >= 1", _fresh, id="sweep-jobs-fraction"),
    pytest.param(["sweep", "--p", "1:2"], "--p", "'1:2'", "lo:hi:n", _fresh,
                 id="sweep-range-without-count"),
    pytest.param(["sweep", "--p", "1:2:2.5"], "--p", "'1:2:2.5'", "whole number >= 1", _fresh,
                 id="sweep-range-fractional-count"),
    pytest.param(["sweep", "--p", "0:2:3"], "--p", "'0:2:3'", "lo > 0 and hi > 0", _fresh,
                 id="sweep-range-through-zero"),
    pytest.param(["sweep", "--v-impulse", "1e-3,abc"], "--v-impulse", "'1e-3,abc'",
                 "expected numbers: a,b,c or lo:hi:n", _fresh, id="sweep-list-with-word"),
    pytest.param(["sweep", "--v-impulse", "1e-3,nan"], "--v-impulse", "'1e-3,nan'",
                 "expected finite numbers", _fresh, id="sweep-list-with-nan"),
    pytest.param(["sweep", "--grains", "100,2.5"], "--grains", "'100,2.5'", "expected whole numbers",
                 _fresh, id="sweep-non-integer-grains"),
    pytest.param(["sweep", "--grains", "100", "--p", "1.5,0.5"], "--p", "0.5",
                 "expected 1 <= p <= 10", _fresh, id="sweep-value-the-scene-refuses"),
    # reproduce
    pytest.param(["reproduce", "--quick", "--jobs", "0"], "--jobs", "got 0",
                 "expected a whole number >= 1", _fresh, id="reproduce-jobs-zero"),
    pytest.param(["reproduce", "--quick", "--grains", "2.5"], "--grains", "2.5",
                 "expected a whole number", _fresh, id="reproduce-non-integer-grains"),
    pytest.param(["reproduce", "--quick", "--grains", "1000000"], "--grains", "1000000",
                 "a scene of the paper's plan refuses it", _fresh,
                 id="reproduce-grains-the-plan-refuses"),
    pytest.param(["reproduce", "--decks", "TMP/decks"], "--decks", "decks",
                 "holds files granchain did not write", _foreign_decks,
                 id="reproduce-decks-not-replaceable"),
    # bench and stress
    pytest.param(["bench", "--scenes", "weak,nope"], "--scenes", "'nope'",
                 "expected some of weak, strong", _fresh, id="bench-unknown-scene"),
    pytest.param(["bench", "--repeats", "0"], "--repeats", "got 0", "expected a whole number >= 1",
                 _fresh, id="bench-repeats-zero"),
    pytest.param(["stress", "--drift-steps", "10"], "--drift-steps", "got 10",
                 "expected a whole number from 100 to 100000000", _fresh,
                 id="stress-drift-steps-too-few"),
    pytest.param(["stress", "--drift-steps", "2500.5"], "--drift-steps", "2500.5",
                 "expected a whole number from 100", _fresh, id="stress-drift-steps-fraction"),
    pytest.param(["stress", "--engines", "verlet,gromacs"], "--engines", "'gromacs'",
                 "expected some of lammps, verlet, yoshida4, gear3", _fresh,
                 id="stress-unknown-engine"),
]


@pytest.mark.parametrize("args, option, value, allowed, setup", CASES)
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, option, value, allowed,
                                                      setup):
    out = setup(tmp_path)
    args = [a.replace("TMP", str(tmp_path)) for a in args]
    if "--out" not in args:
        args += ["--out", str(out)]
    before = tree(tmp_path)
    try:
        res = granchain(*args, cwd=tmp_path)
        after = tree(tmp_path)
    finally:
        for p in tmp_path.rglob("*"):
            if p.is_dir():
                p.chmod(0o700)
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and res.stdout == ""
    lines = res.stderr.splitlines()
    assert len(lines) == 1, res.stderr
    line = lines[0]
    assert line.startswith("granchain: ")
    assert option in line and value in line and allowed in line, line
    assert after == before                     # nothing written, nothing changed


def test_every_kind_has_its_own_case():
    ids = [p.id for p in CASES]
    assert len(ids) == len(set(ids)) >= 12
    commands = {p.values[0][0] for p in CASES}
    assert commands == {"run", "deck", "sweep", "reproduce", "bench", "stress"}


# -- dumps ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def real_dumps(tmp_path_factory):
    """A short real LAMMPS run (50 grains, three segments): its folder and plan."""
    pl = plan(Scene(grains=50, v_impulse=1e-3))
    folder = tmp_path_factory.mktemp("dumps")
    deck.write(pl, folder)
    with registry.get("lammps").start(pl, folder) as running:
        running.wait(read=False)
    assert len(pl.schedule.segment_ends) >= 2
    return folder, pl


def _broken(folder: Path, tmp: Path, change) -> Path:
    """A copy of the run's folder with segment 1's probe dump changed by ``change``."""
    copy = tmp / "run"
    shutil.copytree(folder, copy)
    path = copy / names.PROBE_DUMP.format(k=1)
    text = path.read_text()
    new = change(text)
    if new is None:
        path.unlink()
    else:
        assert new != text
        path.write_text(new)
    return copy


def _truncate_mid_frame(text):
    # cut after half the atom lines of the middle frame (a frame: 9 header lines, then atoms)
    lines = text.splitlines(keepends=True)
    per_frame = 9 + int(lines[3])
    middle = len(lines) // per_frame // 2
    return "".join(lines[:middle * per_frame + 9 + int(lines[3]) // 2])


def _truncate_mid_line(text):
    return text[:len(text) // 2 + 7]


def _edit_atom_line(text, frame, atom, field, value):
    """``text`` with one field of one atom line replaced (frames: 9 header lines, then atoms)."""
    lines = text.splitlines(keepends=True)
    i = frame * (9 + int(lines[3])) + 9 + atom
    fields = lines[i].split()
    fields[field] = value(fields[field])
    lines[i] = " ".join(fields) + "\n"
    return "".join(lines)


def _garble_a_number(text):
    # the velocity (vz, field 4) of the 4th probe in the 3rd frame: digits become garbage
    return _edit_atom_line(text, 2, 3, 4, lambda v: v[:3] + "#x?" + v[6:])


def _nan_velocity(text):
    return _edit_atom_line(text, 0, 5, 4, lambda v: "nan")


def _wrong_atom(text):
    return _edit_atom_line(text, 1, 5, 0, lambda i: str(int(i) + 1000))   # an id no grain has


@pytest.mark.lammps
@pytest.mark.parametrize("change, words", [
    pytest.param(_truncate_mid_frame, "truncated", id="truncated-mid-frame"),
    pytest.param(_truncate_mid_line, "truncated", id="truncated-mid-line"),
    pytest.param(lambda text: "", "is empty", id="emptied"),
    pytest.param(_garble_a_number, "corrupt", id="garbled-number"),
    pytest.param(_nan_velocity, "not a finite number", id="nan-value"),
    pytest.param(_wrong_atom, "other atoms", id="wrong-atom-id"),
    pytest.param(lambda text: None, "was not written", id="deleted"),
])
def test_a_broken_dump_is_a_clear_engine_error(real_dumps, tmp_path, change, words):
    folder, pl = real_dumps
    # the intact dump reads: the expected steps, finite values
    steps, v, d, moved = dumps.read_probe_segment(folder, pl, 1)
    assert np.array_equal(steps, dumps.expected_probe_steps(pl, 1))
    assert np.isfinite(v).all() and np.isfinite(d).all() and np.abs(v).max() > 0
    assert np.isfinite(moved).all() and moved.shape[1] >= v.shape[1]
    broken = _broken(folder, tmp_path, change)
    with pytest.raises(EngineError) as err:
        dumps.read_probe_segment(broken, pl, 1)
    message = str(err.value)
    assert type(err.value) in (EngineError, StabilityError)   # ours, not a reader's own type
    assert "\n" not in message and names.PROBE_DUMP.format(k=1) in message and words in message


# -- LAMMPS dying mid-run, a dump truncated after it: earlier results stay --------

@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    """A complete small LAMMPS run in ``parent/run``: (out, its files' bytes)."""
    parent = tmp_path_factory.mktemp("pipeline")
    out = parent / "run"
    result = pipeline.run(Scene(grains=200), out)
    assert result.status == "ok"
    return out, tree(out)


def _dies_after_first_segment(original):
    def input_text(pl, lay, style=style.TAILORED, folder=None):
        lines = original(pl, lay, style, folder).splitlines()
        first_run = next(i for i, line in enumerate(lines) if line.startswith("run "))
        return "\n".join(lines[:first_run + 1] + ["no_such_command 1"] + lines[first_run + 1:]) + "\n"
    return input_text


def _truncates_last_dump(original):
    def wait(self, read=True):
        result = original(self, read)
        last = max(self.folder.glob("probes.*.dump"), key=lambda p: int(p.name.split(".")[1]))
        last.write_bytes(last.read_bytes()[:last.stat().st_size // 3])
        return result
    return wait


BREAKS = [
    pytest.param(lambda mp: mp.setattr(deck, "input_text", _dies_after_first_segment(deck.input_text)),
                 "Unknown command", id="lammps-dies-mid-run"),
    pytest.param(lambda mp: mp.setattr(engine.Running, "wait", _truncates_last_dump(engine.Running.wait)),
                 "truncated", id="dump-truncated-after-the-run"),
]


def _left_beside(out: Path) -> list[str]:
    return sorted(p.name for p in out.parent.iterdir())


@pytest.mark.lammps
@pytest.mark.parametrize("breaks, words", BREAKS)
def test_a_failed_run_leaves_the_earlier_result(first_run, monkeypatch, breaks, words):
    out, before = first_run
    breaks(monkeypatch)
    rec = pipeline.run(Scene(grains=200), out)    # a failed run is a record, not a raise
    assert rec.status == "engine_error" and not rec.ok
    message = rec.message
    assert "\n" not in message and words in message and "untouched" in message
    assert tree(out) == before                       # scene.json, probes.npz, ... byte for byte
    # beside it only the failed attempt's record, and no staging folder survives
    assert set(_left_beside(out)) <= {"run", "run.failed"}
    # the attempt is recorded as failed, after LAMMPS ran at least one segment, with nothing
    # measured in it
    failed = out.with_name("run.failed")
    assert rec.out == failed
    assert json.loads((failed / "scene.json").read_text())["status"] == "engine_error"
    assert RunRecord.load(failed).status == "engine_error"
    assert "Loop time of" in (failed / names.LOG).read_text()
    assert not any((failed / f).exists() for f in ("probes.npz", "fit.json", "peaks.csv"))


@pytest.mark.lammps
@pytest.mark.parametrize("breaks, words", BREAKS)
def test_the_cli_reports_a_failed_run_on_one_line(first_run, monkeypatch, capsys, breaks, words):
    out, before = first_run
    breaks(monkeypatch)
    code = cli.main(["run", "--grains", "200", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err.splitlines()
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith("granchain: ") and words in err[0] and "Traceback" not in err[0]
    assert tree(out) == before
    assert set(_left_beside(out)) <= {"run", "run.failed"}
