"""The LAMMPS session: a Ctrl-C while the lammps module loads, while an
instance opens or while a command runs is an interrupt, not an engine failure
(which would publish the run as failed), and the next session can open. No
LAMMPS starts: the module is one that fails as the case needs."""

import pytest
from interrupts import cut_short

from granchain import Scene, plan
from granchain.engines.lammps import engine, session


@pytest.fixture(autouse=True)
def lock_left_free():
    yield
    if session._one_at_a_time.locked():   # the test has failed on it; the next must not hang
        session._one_at_a_time.release()

class _Module:
    """A lammps module whose instance cannot be made: ``exc`` is raised."""

    def __init__(self, exc):
        self.exc = exc

    def lammps(self, cmdargs):
        raise self.exc


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), cut_short()],
                         ids=["itself", "an-import-it-cut-short"])
def test_a_ctrl_c_while_lammps_opens_is_an_interrupt_and_releases_the_session(exc, monkeypatch):
    monkeypatch.setattr(session, "load_lammps", lambda: _Module(exc))
    with pytest.raises(KeyboardInterrupt):
        session.Session()
    assert not session._one_at_a_time.locked()


def test_an_exit_while_lammps_opens_stays_an_exit_and_releases_the_session(monkeypatch):
    monkeypatch.setattr(session, "load_lammps", lambda: _Module(SystemExit(3)))
    with pytest.raises(SystemExit):
        session.Session()
    assert not session._one_at_a_time.locked()


def test_lammps_failing_to_open_is_an_engine_error_and_releases_the_session(monkeypatch):
    from granchain.errors import EngineError
    monkeypatch.setattr(session, "load_lammps", lambda: _Module(RuntimeError("no such package")))
    with pytest.raises(EngineError, match="LAMMPS: no such package"):
        session.Session()
    assert not session._one_at_a_time.locked()


def test_a_ctrl_c_while_the_lammps_module_loads_is_an_interrupt(monkeypatch):

    def load(name):
        raise cut_short()
    monkeypatch.setattr(session, "_module", None)
    monkeypatch.setattr(session.mpi, "init", lambda: None)
    monkeypatch.setattr(session.imports, "quietly", load)
    with pytest.raises(KeyboardInterrupt):
        session.load_lammps()


def test_a_command_cut_short_by_a_ctrl_c_is_an_interrupt():
    from granchain.errors import EngineError

    def command(text):
        raise cut_short()
    with pytest.raises(KeyboardInterrupt):
        session.Session._call(command, "run 10")
    with pytest.raises(EngineError, match="LAMMPS: Unknown command"):
        session.Session._call(lambda text: (_ for _ in ()).throw(Exception("Unknown command")), "x")


class _Opened:
    """A session that opens and fails as its run starts (``exc``)."""

    closed = 0

    def __init__(self, log=None):
        pass

    def version(self):
        return "test"

    def start(self, lines):
        raise KeyboardInterrupt

    def close(self):
        _Opened.closed += 1


def test_a_run_cut_short_as_it_starts_closes_its_session(monkeypatch, tmp_path):
    monkeypatch.setattr(engine, "Session", _Opened)
    monkeypatch.setattr(_Opened, "closed", 0)
    with pytest.raises(KeyboardInterrupt):
        engine.Running(plan(Scene(grains=3)), tmp_path)
    assert _Opened.closed == 1
