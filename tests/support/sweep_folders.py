"""A sweep folder's index and whether its scenes are complete (shared by the
Dask tests)."""

import json
from pathlib import Path

from granchain.jobs import sweep


def index(out: Path) -> list[dict]:
    return json.loads((out / sweep.INDEX_JSON).read_text())["scenes"]


def check_complete(out: Path, entries):
    """Every entry ok, its folder a complete run whose record says ok."""
    for e in entries:
        assert e["status"] == "ok", e
        assert sweep.finished(out / "scenes" / e["key"]) is not None, e["key"]
    stored = {p.name for p in (out / "scenes").iterdir() if not p.name.startswith(".")}
    assert stored == {e["key"] for e in entries}
