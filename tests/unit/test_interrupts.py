"""A Ctrl-C is exit status 130 and one line, however it reaches the command:
as itself, or as the error of what it cut short (an extension module's import,
made while LAMMPS runs, turns it into an ImportError)."""

import dataclasses
import importlib

import pytest
from interrupts import cut_short

main = importlib.import_module("granchain.cli.main")   # the module; granchain.cli.main is its function

LINE = "granchain: interrupted; earlier results are untouched\n"


def _raising(exc):
    def run(args, context):
        raise exc
    return run


def _chained_without_from():
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise OSError("interrupted system call")
    except OSError as exc:
        return exc


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), cut_short(), _chained_without_from()],
                         ids=["itself", "an-import-it-cut-short", "an-error-raised-while-handling-it"])
def test_a_ctrl_c_exits_130_with_one_line(exc, monkeypatch, capsys):
    monkeypatch.setitem(main.COMMANDS, "deck", dataclasses.replace(main.COMMANDS["deck"],
                                                                     run=_raising(exc)))
    assert main.main(["deck", "--out", "unused"]) == 130
    assert capsys.readouterr().err == LINE


def test_an_error_no_interrupt_caused_is_not_taken_for_one(monkeypatch):
    monkeypatch.setitem(main.COMMANDS, "deck", dataclasses.replace(
        main.COMMANDS["deck"], run=_raising(ImportError("a missing library"))))
    with pytest.raises(ImportError, match="a missing library"):
        main.main(["deck", "--out", "unused"])

