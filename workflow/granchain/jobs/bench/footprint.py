"""What a sweep keeps of a small scene: a sweep of one 30-bead steel chain at
0.1 m/s with the reference alone (``TINY``), run as a user types it, and what
each file of its scene folder takes, in bytes and on disk. On disk is what
``du`` counts: the blocks the file system gives each file (``st_blocks``), and
the folder's own, so a small file takes a whole block."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from ... import verify
from ..sweep import INDEX_JSON

TINY = ["sweep", "--material", "steel", "--diameter", "8 mm", "--gravity", "0",
        "--grains", "30", "--v-impulse", "0.1 m/s", "--engine", "reference", "--quiet"]
BLOCK = 512                     # the unit of st_blocks (POSIX)


def on_disk(path: Path) -> int:
    """The bytes of the blocks ``path`` itself takes (a folder: its own, not its files')."""
    return path.lstat().st_blocks * BLOCK


def footprint(work: Path) -> dict:
    """Sweep ``TINY`` into ``work/tiny``; its one scene's files (name, bytes, on
    disk), their totals with the folder's own blocks, and whether ``verify``
    finds the sweep intact."""
    out = work / "tiny"
    res = subprocess.run([sys.executable, "-m", "granchain", *TINY, "--out", str(out)],
                         capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"granchain sweep failed: {res.stderr.strip()[-400:]}")
    (entry,) = json.loads((out / INDEX_JSON).read_text())["scenes"]
    scene = out / "scenes" / entry["key"]
    files = [{"file": p.name, "bytes": p.stat().st_size, "disk_bytes": on_disk(p)}
             for p in sorted(scene.iterdir()) if p.is_file()]
    found = verify.check(out).found
    return {"command": ["granchain", *TINY], "status": entry["status"], "files": files,
            "bytes": sum(f["bytes"] for f in files),
            "disk_bytes": on_disk(scene) + sum(f["disk_bytes"] for f in files),
            "verify": "intact" if not found else "; ".join(found)}
