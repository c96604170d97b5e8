"""Damaged stored scenes: ``granchain verify`` finds each one, and a rerun of
the sweep computes exactly those again."""

import os
import subprocess
import sys

from granchain import Scene, store
from granchain.jobs import sweep

# A child reaches the state the test waits for within seconds on any machine
# that runs the suite; the limit only keeps a broken child from hanging it.
DEADLINE_S = 120


def granchain(*args, env=None, **kwargs):
    return subprocess.run([sys.executable, "-m", "granchain", *args], capture_output=True,
                          text=True, timeout=DEADLINE_S, env={**os.environ, **(env or {})}, **kwargs)


def test_damaged_scenes_are_found_by_verify_and_computed_again(tmp_path):
    """A stored sweep's scenes truncated, emptied, altered with the same size, or
    left without a manifest: ``verify`` names each file, and the next sweep
    computes exactly those scenes again, saying why, after which all is intact."""
    grid = [Scene(grains=g, v_impulse=0.01, engine="reference") for g in (100, 110, 120, 130, 140)]
    out = tmp_path / "s"
    assert not sweep.run(grid, out, jobs=1, quiet=True).failures
    keys = [sweep.key(s) for s in grid]
    scenes = out / "scenes"
    assert granchain("verify", str(out)).returncode == 0

    os.truncate(scenes / keys[0] / "peaks.csv", 200)
    (scenes / keys[1] / "fit.json").write_text("")
    raw = bytearray((scenes / keys[2] / "probes.npz").read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    (scenes / keys[2] / "probes.npz").write_bytes(bytes(raw))
    (scenes / keys[3] / store.MANIFEST).unlink()
    res = granchain("verify", str(out))
    assert res.returncode == 1
    lines = res.stdout.splitlines()
    for k, what in [(keys[0], "peaks.csv: altered (200 bytes"), (keys[1], "fit.json: altered (0 bytes"),
                    (keys[2], "probes.npz: altered (its sha256"), (keys[3], "manifest.json: no manifest")]:
        assert any(line.startswith(str(scenes / k / what)) for line in lines), (what, lines)
    assert not any(keys[4] in line for line in lines)

    log = tmp_path / "progress.txt"
    with open(log, "w") as stream:
        again = sweep.run(grid, out, jobs=1, stream=stream)
    assert [e["source"] for e in again.entries] == ["computed"] * 4 + ["cached"]
    said = log.read_text()
    for k, why in zip(keys, ["does not match its manifest (peaks.csv", "does not match its manifest (fit.json",
                             "does not match its manifest (probes.npz", "has no manifest"]):
        assert f"recomputing scene {k}" in said and why in said, said
    assert granchain("verify", str(out)).returncode == 0
