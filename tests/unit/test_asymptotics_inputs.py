"""granchain asymptotics: refused input, a folder it may not write, and the
estimate of the full study's time."""

import math

import pytest

from granchain.jobs import asymptotics


def command(out, *extra):
    return ["asymptotics", "--quick", "--out", str(out), *extra]


@pytest.mark.parametrize("extra, option", [(("--grains", "10"), "--grains"),
                                           (("--grains", "2.5"), "--grains"),
                                           (("--jobs", "0"), "--jobs")])
def test_bad_input_is_refused(tmp_path, extra, option, granchain_cli):
    out = tmp_path / "never"
    res = granchain_cli(*command(out, *extra))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"granchain: {option}:")
    assert "Traceback" not in res.stderr and not out.exists()


def test_foreign_folder_is_refused(tmp_path, granchain_cli):
    (tmp_path / "mine.txt").write_text("not granchain's")
    res = granchain_cli(*command(tmp_path))
    assert res.returncode == 2 and res.stderr.startswith("granchain: --out:")


def test_estimate_of_the_full_study():
    est = asymptotics.estimate(asymptotics.FULL)
    # the brief's budget: 45 min on 2 cores with the compiled reference
    assert est["wall_s_fast"] < 45 * 60
    assert est["wall_s_numpy"] > est["wall_s_fast"]
    assert math.isclose(est["core_s_fast"] / 2, est["wall_s_fast"], rel_tol=0.35)
