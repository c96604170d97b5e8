"""Atomic outputs: a run is built in a hidden staging folder and published by
rename, so a folder that exists under its own name is always complete."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .errors import InputError


def _clean(obj):
    """JSON-ready: NaN and inf become null, numpy scalars plain numbers."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    return obj


def json_text(obj) -> str:
    return json.dumps(_clean(obj), indent=2, allow_nan=False) + "\n"


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to a temporary name beside ``path``, then rename it over."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_json(path: Path, obj) -> None:
    write_atomic(path, json_text(obj))


def _cell(v) -> str:
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else ""    # empty = not measured
    if isinstance(v, (int, np.integer)) and not isinstance(v, bool):
        return str(int(v))
    return str(v)


def write_csv(path: Path, rows, columns) -> None:
    """Rows (dicts) as CSV: floats round-trip, NaN is an empty cell."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(columns)
    for row in rows:
        w.writerow([_cell(row[c]) for c in columns])
    write_atomic(path, buf.getvalue())


MARKER = ".granchain"     # in every folder that publish() writes


def replaceable(folder: Path) -> bool:
    """A folder granchain may replace: absent, empty, or one it wrote itself
    (its marker, or a run's scene.json, or a deck's in.granchain)."""
    if not folder.exists():
        return True
    if not folder.is_dir():
        return False
    if (folder / MARKER).exists() or not any(folder.iterdir()):
        return True
    try:
        if "inputs" in json.loads((folder / "scene.json").read_text()):
            return True
    except (OSError, ValueError):
        pass
    try:
        with open(folder / "in.granchain") as fh:
            return fh.readline().startswith("# granchain")
    except OSError:
        return False


def check_writable(out: Path, replace: bool = False) -> Path:
    """Resolve ``out`` and make sure its parent can hold it; refuse otherwise.
    With ``replace``, ``out`` will be replaced whole: refuse a folder granchain
    did not write (it would be deleted)."""
    out = Path(out).expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise InputError("--out", str(out), "expected a folder, and this is a file")
    if replace and not replaceable(out):
        raise InputError("--out", str(out), "exists and holds files granchain did not write; "
                                             "choose a new or empty folder")
    parent = out.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--out", str(out), f"cannot create its parent folder ({exc.strerror})")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError("--out", str(out), "its parent folder is not writable")
    return out


@contextlib.contextmanager
def staging(out: Path):
    """A fresh hidden folder beside ``out``; removed if the block fails."""
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def publish(tmp: Path, out: Path) -> None:
    """Replace ``out`` with ``tmp`` by two renames; the old folder goes last,
    and comes back if the second rename fails."""
    if not replaceable(out):
        raise InputError("--out", str(out), "exists and holds files granchain did not write")
    (tmp / MARKER).write_text("written by granchain; replaced whole by the next run\n")
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.rename(out, old / "run")
    try:
        os.rename(tmp, out)
    except OSError:
        if old is not None:
            os.rename(old / "run", out)
            shutil.rmtree(old, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def save_npz(path: Path, arrays: dict) -> None:
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
