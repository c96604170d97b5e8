"""What ``granchain bench --run`` counts of a sweep's small scene (jobs/bench/footprint.py):
its files as the scene folder holds them, their bytes, and the disk they take as the
system's ``du`` counts it."""

import json
import os
import subprocess

from granchain.jobs import sweep
from granchain.jobs.bench import footprint


def test_the_small_scene_is_counted_file_by_file_as_du_counts_it(tmp_path):
    tiny = footprint.footprint(tmp_path)
    (entry,) = json.loads((tmp_path / "tiny" / sweep.INDEX_JSON).read_text())["scenes"]
    scene = tmp_path / "tiny" / "scenes" / entry["key"]
    assert tiny["status"] == entry["status"] == "ok"
    assert tiny["verify"] == "intact"
    # every file the folder holds (hidden ones too), and nothing else
    assert [f["file"] for f in tiny["files"]] == sorted(os.listdir(scene))
    assert {f["file"]: f["bytes"] for f in tiny["files"]} == \
        {name: (scene / name).stat().st_size for name in os.listdir(scene)}
    assert tiny["bytes"] == sum(f["bytes"] for f in tiny["files"])
    # du -sk: the folder's blocks and its files', in KiB
    du = subprocess.run(["du", "-sk", str(scene)], capture_output=True, text=True, check=True)
    assert tiny["disk_bytes"] == int(du.stdout.split()[0]) * 1024
    # a file of a few bytes still takes a whole block
    marker = next(f for f in tiny["files"] if f["file"] == ".granchain")
    assert marker["bytes"] < 100 and marker["disk_bytes"] == os.statvfs(scene).f_bsize
