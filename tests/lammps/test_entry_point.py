"""The installed command: ``python -m granchain`` prints its version and its
commands."""

import subprocess
import sys


def test_module_and_version_from_the_command_line():
    from importlib.metadata import version
    res = subprocess.run([sys.executable, "-m", "granchain", "--version"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.splitlines()[0] == f"granchain {version('granchain')}"
    assert "CITATION.cff" in res.stdout     # with the commit, LAMMPS's version, what to cite
    res = subprocess.run([sys.executable, "-m", "granchain", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0
    for command in ("run", "deck", "sweep", "reproduce", "bench", "stress"):
        assert command in res.stdout
