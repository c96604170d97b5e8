"""``granchain --version`` says what a methods section needs (granchain's
version and commit; LAMMPS, Python, NumPy and MDAnalysis; what to cite), and
every run's record.json carries the citation beside its other keys."""

import platform
from importlib import metadata
from pathlib import Path

import numpy as np

import granchain
from granchain import record


def test_version_names_the_software_its_versions_and_what_to_cite(granchain_cli):
    res = granchain_cli("--version")
    assert res.returncode == 0 and res.stderr == ""
    lines = res.stdout.splitlines()
    assert lines[0] == f"granchain {granchain.__version__}"      # the first line as before
    assert lines[1] == f"commit {record.git_commit() or 'unknown (not a git checkout)'}"
    lammps = metadata.version("lammps")
    assert lines[2].startswith("LAMMPS 20") and f"lammps {lammps}" in lines[2]
    assert lines[3:6] == [f"Python {platform.python_version()}", f"NumPy {np.__version__}",
                          f"MDAnalysis {metadata.version('MDAnalysis')}"]
    assert lines[6] == "cite: see CITATION.cff (granchain) and Phys. Rev. E 63, 061310 (2001)"
    assert len(lines) == 7


def test_the_lammps_version_is_the_one_a_run_records():
    # lammps.__version__ has the form of lammps.version(), which scene.json records
    import lammps
    assert record.lammps_version().split()[0] == str(lammps.__version__)


def test_record_json_keeps_its_keys_and_adds_the_citation(tmp_path):
    rec = record.RunRecord(status="ok", out=Path(tmp_path), inputs={"grains": 10},
                           derived={"steps": 1})
    doc = rec.to_json()
    assert list(doc) == ["status", "scene", "exponents", "theory_weak", "crosscheck",
                         "timings", "files", "cite"]
    assert doc["cite"] == {**record.CITE, "version": granchain.__version__}
    assert doc["cite"]["reproduces"]["doi"] == "10.1103/PhysRevE.63.061310"
    rec.write(tmp_path)
    assert record.RunRecord.load(tmp_path) == rec      # load reads what it knows, as before


def test_git_is_asked_for_the_commit_once_per_process(monkeypatch):
    """A sweep's every scene records the commit: git runs for the first alone."""
    import subprocess
    calls = []
    real = subprocess.run

    def counted(*args, **kwargs):
        calls.append(args[0])
        return real(*args, **kwargs)

    record.git_commit.cache_clear()
    monkeypatch.setattr(subprocess, "run", counted)
    first = record.git_commit()
    asked = len(calls)
    assert [record.git_commit() for _ in range(3)] == [first] * 3
    assert asked >= 1 and len(calls) == asked and all(c[0] == "git" for c in calls)
