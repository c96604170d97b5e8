"""Staging, recovery and publishing: a folder under its own name is always whole.

Beside DIR lives only the hidden folder ``.staging`` (``names.WORK``, removed
once empty), and in it folders named for DIR, each with a lock its process
holds:

- ``DIR.setup-*``: being made (renamed once its lock is held; stale after a minute);
- ``DIR.partial-*``: a run being built; after an exchange, the displaced old run
  (no lock file);
- ``DIR.old-*``: where the fallback publish moves the old run aside (``run`` inside).

They are kept apart from DIR's siblings so that finding what a kill left of
one folder looks only at the folders in the making, never at every folder
beside it: a sweep's scenes are thousands of siblings.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path

from . import renames
from .fs import StoreError, failure, fsync_dir, ordinary_mode, replaceable
from .locks import is_free, lock_fd, release_fd
from .manifest import seal
from .names import BASE, LOCK, MANIFEST, WORK
from ..errors import InputError

SETUP_STALE_S = 60.0      # a folder still being set up after this long was left by a kill
RETRIES = 5               # attempts at making a folder in WORK while others may remove it
PAUSE_AT = "GRANCHAIN_PAUSE_AT"          # test hook: a step of publish() to stop at ...
PAUSE_MARKER = "GRANCHAIN_PAUSE_MARKER"  # ... after writing this file (then sleep until killed)


def _pause(step: str) -> None:
    """Stop at ``step`` when the test hook asks: write the marker file, then wait
    until it is removed (the fault tests kill the process there, or release it)."""
    if os.environ.get(PAUSE_AT) == step:
        marker = Path(os.environ[PAUSE_MARKER])
        marker.write_text(f"{os.getpid()} {step}\n")
        deadline = time.time() + 3600
        while marker.exists() and time.time() < deadline:
            time.sleep(0.01)


def identity(folder: Path) -> str:
    """What tells one publication of ``folder`` from another: its inode and its
    manifest's hash ("absent" if there is none)."""
    try:
        ino = os.stat(folder).st_ino
    except FileNotFoundError:
        return "absent"
    try:
        sha = hashlib.sha256((Path(folder) / MANIFEST).read_bytes()).hexdigest()
    except OSError:
        sha = "-"
    return f"{ino}:{sha}"


def work_folder(out: Path) -> Path:
    """Where the hidden working folders of ``out`` live (``WORK`` beside it)."""
    return Path(out).parent / WORK


def _hidden(out: Path, kind: str) -> list[Path]:
    """The working folders of ``out`` of ``kind``; none if ``WORK`` is gone, even
    while it is listed (another process removes it once empty: ``_tidy``)."""
    try:
        return sorted(work_folder(out).glob(f"{glob.escape(out.name)}.{kind}-*"))
    except FileNotFoundError:
        return []


def recover(out: Path) -> None:
    """Put right what killed processes left beside ``out``: a run the fallback
    publish had moved aside is put back if ``out`` is missing (else removed);
    staging folders whose process is gone, and old runs an exchange displaced,
    are removed. Folders whose lock is held are left alone."""
    for old in _hidden(out, "setup"):
        try:
            if time.time() - old.stat().st_mtime > SETUP_STALE_S:   # killed while being made
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            continue
    for old in _hidden(out, "old"):
        if is_free(old / LOCK) is False:
            continue           # a publish in progress
        if (old / "run").is_dir() and not os.path.lexists(out):
            with contextlib.suppress(OSError):
                renames.rename_noreplace(old / "run", out)
        shutil.rmtree(old, ignore_errors=True)
    for old in _hidden(out, "partial"):
        if is_free(old / LOCK) is not False:   # dead, or displaced by an exchange
            shutil.rmtree(old, ignore_errors=True)
    with contextlib.suppress(OSError):
        if out.is_dir() and os.path.exists(out / LOCK) and is_free(out / LOCK):
            (out / LOCK).unlink()              # left by a kill just after an exchange



def _locked_folder(out: Path, kind: str) -> tuple[Path, int]:
    """A fresh hidden folder ``WORK/OUT.<kind>-*`` whose LOCK this process holds.
    Made under another name and renamed once locked: a folder named so is never
    seen before its lock is held, so recover() cannot take a live one. The lock
    file says who holds it, ``BASE`` which publication of ``out`` it started from."""
    work = work_folder(out)
    for attempt in range(RETRIES):   # another process may remove WORK once empty (``_tidy``)
        try:
            work.mkdir(exist_ok=True)
            setup = Path(tempfile.mkdtemp(prefix=f"{out.name}.setup-", dir=work))
            ordinary_mode(setup, folder=True)
            break
        except (FileNotFoundError, FileExistsError):
            if attempt == RETRIES - 1:
                raise
    lock = os.open(setup / LOCK, os.O_CREAT | os.O_RDWR, 0o600)
    try:
        lock_fd(lock, setup / LOCK)
        os.write(lock, f"{os.getpid()}\n".encode())   # who builds it (for a person, or a test)
        (setup / BASE).write_text(f"{out.name}\n{identity(out)}\n")
        folder = setup.with_name(setup.name.replace(".setup-", f".{kind}-", 1))
        os.rename(setup, folder)
    except BaseException:
        release_fd(lock)
        shutil.rmtree(setup, ignore_errors=True)
        raise
    return folder, lock


@contextlib.contextmanager
def staging(out: Path):
    """A fresh hidden folder beside ``out``; removed if the block fails, and by
    a later staging of ``out`` if its process is killed."""
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        recover(out)
        tmp, lock = _locked_folder(out, "partial")
    except StoreError:
        raise
    except OSError as exc:
        raise StoreError(exc.errno, f"cannot stage {out}: {failure(exc)}", str(out)) from exc
    try:
        yield tmp
    except StoreError:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    except OSError as exc:     # a full disk, a file-size limit: named, on one line
        shutil.rmtree(tmp, ignore_errors=True)
        raise StoreError(exc.errno, f"cannot write {exc.filename or tmp}: {exc.strerror}; "
                                    f"{_left(out)}", str(exc.filename or tmp)) from exc
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    finally:
        release_fd(lock)
        _tidy(out)


def _tidy(out: Path) -> None:
    """``WORK`` beside ``out`` removed once it holds nothing, so that a run
    leaves only its folder (a process that stages meanwhile makes it again)."""
    with contextlib.suppress(OSError):
        work_folder(out).rmdir()


def _left(out: Path) -> str:
    return f"{out} keeps its previous content" if out.exists() else f"{out} was not written"






def publish(tmp: Path, out: Path) -> None:
    """Replace ``out`` with the staging folder ``tmp``, atomically: at every
    instant ``out`` is the whole old folder or the whole new one. ``tmp`` is
    sealed first (every file fsynced, the manifest last), then swapped in by one
    ``renameat2(RENAME_EXCHANGE)`` (or, where there is none, two renames whose
    first leaves the old folder where recover() puts it back); the parent is
    fsynced, then the displaced old folder is removed."""
    out = Path(out)
    if not replaceable(out):
        raise InputError("out", str(out), "exists and holds files granchain did not write")
    try:
        recover(out)           # what a kill left beside it (this staging's lock is held)
        base = _started_from(tmp, out)
        seal(tmp)
        _pause("sealed")
        _swap(tmp, out, base)
    except StoreError:
        raise
    except OSError as exc:
        raise StoreError(exc.errno, f"cannot publish {out}: {failure(exc)}; {_left(out)}",
                         str(out)) from exc


def _started_from(tmp: Path, out: Path) -> str | None:
    """The publication of ``out`` that the staging folder ``tmp`` started from
    (None: not staged for ``out``, as a failed run published beside it)."""
    try:
        lines = (tmp / BASE).read_text().splitlines()
        (tmp / BASE).unlink()
    except OSError:
        return None
    return lines[1] if len(lines) >= 2 and lines[0] == out.name else None


def _overtaken(out: Path) -> StoreError:
    return StoreError(errno.EEXIST, f"{out} was published by another process while this one "
                                    f"ran; that result is kept whole and this one is discarded",
                      str(out))


def _swap(tmp: Path, out: Path, base: str | None) -> None:
    """``tmp`` in place of ``out``. With ``base`` (the publication ``tmp`` started
    from), a publication by another process since then wins: it is kept (swapped
    back if need be) and StoreError says so."""
    try:
        renames.rename_noreplace(tmp, out)            # nothing there yet
    except FileExistsError:
        if base == "absent":
            raise _overtaken(out) from None
    else:
        fsync_dir(out.parent)
        (out / LOCK).unlink(missing_ok=True)
        return
    if base is not None and identity(out) != base:
        raise _overtaken(out)
    if renames.renameat2(tmp, out, renames.RENAME_EXCHANGE):  # tmp now holds the old folder, without a lock file
        fsync_dir(out.parent)
        if base is not None and identity(tmp) != base:   # another one published just before
            renames.renameat2(tmp, out, renames.RENAME_EXCHANGE)
            fsync_dir(out.parent)
            raise _overtaken(out)
        _pause("exchanged")
        (out / LOCK).unlink(missing_ok=True)
        shutil.rmtree(tmp, ignore_errors=True)
        return
    aside, lock = _locked_folder(out, "old")
    try:
        os.rename(out, aside / "run")
        _pause("moved-aside")
        try:
            os.rename(tmp, out)
        except OSError:
            os.rename(aside / "run", out)
            raise
        fsync_dir(out.parent)
        (out / LOCK).unlink(missing_ok=True)
        _pause("published")
    finally:
        release_fd(lock)
    shutil.rmtree(aside, ignore_errors=True)


