"""The cluster tier runs where SLURM answers: ``sinfo`` (with ``SLURM_CONF``,
as ``scripts/local-slurm start`` prints it) reports a node that takes jobs.
Where it does not, the tier is skipped, saying why, except under CI
(``CI=true``), where a missing SLURM is a failure: ``.ci/run`` starts one."""

import os
import shutil
import subprocess

import pytest


def slurm_missing() -> str | None:
    """Why SLURM does not answer here, or None where it does."""
    if shutil.which("sinfo") is None or shutil.which("sbatch") is None:
        return "no sinfo or sbatch on PATH"
    try:
        res = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True,
                             timeout=20)
    except subprocess.TimeoutExpired:
        return "sinfo did not answer in 20 s"
    if res.returncode:
        return f"sinfo failed: {(res.stderr or res.stdout).strip().splitlines()[-1:]}"
    states = res.stdout.split()
    if not any(s.rstrip("*~#") in ("idle", "mixed", "allocated", "completing") for s in states):
        return f"no node takes jobs (sinfo says {states or 'nothing'})"
    return None


@pytest.fixture(scope="session")
def slurm():
    why = slurm_missing()
    if why is not None:
        advice = "; start one with: eval \"$(scripts/local-slurm start)\""
        if os.environ.get("CI") == "true":
            pytest.fail(f"SLURM does not answer under CI: {why}{advice}", pytrace=False)
        pytest.skip(f"SLURM does not answer: {why}{advice}")
