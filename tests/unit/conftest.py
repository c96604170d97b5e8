"""The unit tier runs no LAMMPS: opening a LAMMPS session here fails the test."""

import pytest

from granchain.engines.lammps import session


@pytest.fixture(autouse=True)
def no_lammps(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a unit test opened LAMMPS; it belongs in tests/lammps")
    monkeypatch.setattr(session.Session, "__init__", refuse)
