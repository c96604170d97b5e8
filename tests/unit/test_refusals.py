"""Bad input: every CLI option and scene field is checked before any engine
starts; a bad value is one line on stderr naming the option, the value and
what is allowed, exit status 2, no traceback, nothing written."""

import os
from pathlib import Path

import pytest

ROOT = os.geteuid() == 0     # root ignores permission bits


def tree(root: Path) -> dict:
    """Every path under ``root``, relative, with its bytes (None for a folder)."""
    return {str(p.relative_to(root)): (None if p.is_dir() else p.read_bytes())
            for p in sorted(root.rglob("*"))}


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
                 "expected numbers or quantities with a unit: a,b,c or lo:hi:n", _fresh, id="sweep-list-with-word"),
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
                                                      setup, granchain_cli, monkeypatch):
    out = setup(tmp_path)
    args = [a.replace("TMP", str(tmp_path)) for a in args]
    if "--out" not in args:
        args += ["--out", str(out)]
    before = tree(tmp_path)
    try:
        monkeypatch.chdir(tmp_path)
        res = granchain_cli(*args)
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
