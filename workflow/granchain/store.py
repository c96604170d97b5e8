"""Atomic outputs: a run is built in a hidden staging folder and published by
rename, so a folder that exists under its own name is always complete."""

from __future__ import annotations

import contextlib
import csv
import errno
import fcntl
import glob
import io
import json
import math
import os
import shutil
import tempfile
import time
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


def check_writable(out: Path, replace: bool = False, index: str | None = None,
                   create: bool = True) -> Path:
    """Resolve ``out`` and make sure its parent can hold it; refuse otherwise.
    With ``replace``, ``out`` will be replaced whole: refuse a folder granchain
    did not write (it would be deleted). With ``index`` (a sweep's index file),
    files are added to ``out``: refuse a folder that holds files but neither
    that index nor a ``scenes`` folder (its files could be overwritten).
    ``create`` makes the parent folder; without it nothing is written, and the
    nearest existing folder above ``out`` must be writable."""
    if not str(out).strip():
        raise InputError("out", str(out), "expected a folder name")
    out = Path(out).expanduser().resolve()
    if out.parent == out:
        raise InputError("out", str(out), "expected a folder below the file system's root")
    if out.exists() and not out.is_dir():
        raise InputError("out", str(out), "expected a folder, and this is a file")
    if replace and not replaceable(out):
        raise InputError("out", str(out), "exists and holds files granchain did not write; "
                                             "choose a new or empty folder")
    if (index is not None and out.is_dir() and any(out.iterdir())
            and not (out / index).exists() and not (out / "scenes").is_dir()):
        raise InputError("out", str(out), "holds files granchain did not write and is no "
                                             "sweep folder; choose a new or empty folder")
    parent = out.parent
    try:
        if create:
            parent.mkdir(parents=True, exist_ok=True)
        else:
            parent = next(p for p in (parent, *parent.parents) if p.exists())
            if not parent.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(parent))
    except OSError as exc:
        raise InputError("out", str(out), f"cannot create its parent folder ({exc.strerror})")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError("out", str(out), "its parent folder is not writable")
    return out


LOCK = ".staging.lock"    # in a staging folder, locked while its process builds it
SETUP_STALE_S = 60.0      # a folder still being set up after this long was left by a kill


def clear_stale(out: Path) -> None:
    """Remove the staging folders beside ``out`` that a killed process left: the
    lock of a folder whose process is gone is free (the system releases it)."""
    for old in out.parent.glob(f".{glob.escape(out.name)}.setup-*"):
        try:
            if time.time() - old.stat().st_mtime > SETUP_STALE_S:   # killed while being made
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            continue
    for old in out.parent.glob(f".{glob.escape(out.name)}.partial-*"):
        try:
            fd = os.open(old / LOCK, os.O_RDWR)
        except OSError:
            continue           # no lock yet: a staging folder being set up
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            continue           # held: a run in progress
        finally:
            os.close(fd)
        shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def staging(out: Path):
    """A fresh hidden folder beside ``out``; removed if the block fails, and by
    a later staging of ``out`` if its process is killed."""
    out.parent.mkdir(parents=True, exist_ok=True)
    clear_stale(out)
    # made under another name and renamed once locked: a folder named .partial- is
    # never seen before its lock is held, so clear_stale cannot take a live one
    setup = Path(tempfile.mkdtemp(prefix=f".{out.name}.setup-", dir=out.parent))
    lock = os.open(setup / LOCK, os.O_CREAT | os.O_RDWR, 0o600)
    fcntl.flock(lock, fcntl.LOCK_EX)
    os.write(lock, f"{os.getpid()}\n".encode())   # who builds it (for a person, or a test)
    tmp = setup.with_name(setup.name.replace(".setup-", ".partial-", 1))
    os.rename(setup, tmp)
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        os.close(lock)


@contextlib.contextmanager
def locked(path: Path):
    """Hold an exclusive lock on the file ``path`` (made if missing) for the block;
    the system releases it if the process dies."""
    fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


CLAIMS = ".claims"         # beside the run folders of a sweep: one lock file per key


def claim(folder: Path):
    """The lock that makes one process at a time compute the run ``folder``
    (``.claims/NAME`` beside it): a second one waits, then finds it done."""
    folder = Path(folder)
    (folder.parent / CLAIMS).mkdir(parents=True, exist_ok=True)
    return locked(folder.parent / CLAIMS / folder.name)


def publish(tmp: Path, out: Path) -> None:
    """Replace ``out`` with ``tmp`` by two renames; the old folder goes last,
    and comes back if the second rename fails."""
    if not replaceable(out):
        raise InputError("out", str(out), "exists and holds files granchain did not write")
    (tmp / MARKER).write_text("written by granchain; replaced whole by the next run\n")
    (tmp / LOCK).unlink(missing_ok=True)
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
