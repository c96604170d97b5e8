"""Atomic, durable outputs: a run is built in a hidden staging folder, sealed
(every file fsynced, then a manifest of names, sizes and sha256 hashes) and
published by one exchange of names, so a folder that exists under its own name
is always complete, and its manifest tells whether it still is. See
docs/durability.md for the promise and what it rests on."""

from __future__ import annotations

import contextlib
import csv
import ctypes
import errno
import fcntl
import glob
import hashlib
import io
import json
import math
import os
import platform
import shutil
import sys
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


@contextlib.contextmanager
def new_file(path: Path, suffix: str = ".tmp"):
    """A unique temporary name beside ``path`` for the block to write; when the
    block succeeds it is fsynced and renamed over ``path``, and the rename made
    durable: a reader sees the old file or the whole new one, and two writers
    never share a temporary file. Removed if the block fails."""
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        fsync_dir(path.parent)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise named(exc, path) from exc
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path: Path, text: str | bytes) -> None:
    """``path`` holds ``text`` whole and durably (``new_file``)."""
    with new_file(path) as tmp:
        tmp.write_bytes(text.encode() if isinstance(text, str) else text)


def named(exc: OSError, path: Path) -> OSError:
    """``exc`` with ``path`` as its file name when it has none (a failed write does not say)."""
    if exc.filename is not None:
        return exc
    return type(exc)(exc.errno, exc.strerror, str(path))


def fsync_dir(folder: Path) -> None:
    """Make the names in ``folder`` (renames, new files) durable."""
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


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


def read_csv_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file as ``write_csv`` wrote it, each a dict of its cells."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        raise ValueError("empty")
    head, body = rows[0], rows[1:]
    if any(len(r) != len(head) for r in body):
        raise ValueError(f"a row does not have the header's {len(head)} cells")
    return [dict(zip(head, r)) for r in body]


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A numeric table that ``write_csv`` wrote, by column (an empty cell is NaN)."""
    rows = read_csv_rows(path)
    return {c: np.array([float(r[c]) if r[c] else np.nan for r in rows])
            for c in (rows[0] if rows else {})}


MARKER = ".granchain"       # in every folder that publish() writes
MANIFEST = "manifest.json"  # in every folder that publish() writes: its files, sizes, hashes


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


class StoreError(OSError):
    """A folder or file that cannot be written, locked or published; the message
    names the path and the cause on one line."""

    def __str__(self):
        return self.strerror


def failure(exc: OSError) -> str:
    """An OSError on one line: the path, then the system's reason."""
    if isinstance(exc, StoreError) or exc.filename is None:
        return str(exc.strerror or exc)
    return f"{exc.filename}: {exc.strerror}"


# -- locks ------------------------------------------------------------------------
#
# flock where the file system has it; POSIX record locks (lockf) where it refuses
# flock (some network and cluster file systems); a refusal naming the file system
# where it has neither. Both kinds are released by the system when the process
# dies. POSIX locks belong to the process, and closing any descriptor of the file
# drops them, so the locks this process holds are remembered and never reopened.

NO_LOCKS = (errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL, errno.ENOSYS)
BUSY = (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES)
_held: set[tuple[int, int]] = set()     # (device, inode) of the lock files held here


def filesystem(path: Path, mountinfo: str | None = None) -> tuple[str, str]:
    """The type and mount options of the file system that holds ``path``, from
    ``/proc/self/mountinfo`` (the longest mount point above it); ``("unknown",
    "")`` where that cannot be read."""
    path = os.path.realpath(path)
    try:
        text = Path("/proc/self/mountinfo").read_text() if mountinfo is None else mountinfo
    except OSError:
        return "unknown", ""
    best, found = -1, ("unknown", "")
    for line in text.splitlines():
        left, _, right = line.partition(" - ")
        fields, tail = left.split(), right.split()
        if len(fields) < 5 or len(tail) < 3:
            continue
        point = fields[4].replace("\\040", " ")
        inside = path == point or path.startswith(point.rstrip("/") + "/")
        if inside and len(point) > best:
            best, found = len(point), (tail[0], tail[2])
    return found


def _refusal(path: Path) -> StoreError:
    kind, _ = filesystem(Path(path).parent)
    return StoreError(errno.ENOLCK, f"cannot lock {path}: its file system ({kind}) supports "
                                    "neither flock nor POSIX locks; choose a folder on a local "
                                    "disk or on a file system with locks", str(path))


def lock_fd(fd: int, path: Path, block: bool = True,
            flock=fcntl.flock, lockf=fcntl.lockf) -> bool:
    """Lock the open file ``fd`` (the file ``path``) exclusively; False if it is
    held elsewhere and ``block`` is off. Raises StoreError on a file system
    without locks."""
    key = os.fstat(fd)
    for primitive in (flock, lockf):
        try:
            primitive(fd, fcntl.LOCK_EX | (0 if block else fcntl.LOCK_NB))
        except OSError as exc:
            if exc.errno in BUSY and not block:
                return False
            if exc.errno in NO_LOCKS:
                continue
            raise named(exc, path) from exc
        _held.add((key.st_dev, key.st_ino))
        return True
    raise _refusal(path)


def release_fd(fd: int) -> None:
    key = os.fstat(fd)
    _held.discard((key.st_dev, key.st_ino))
    os.close(fd)


def is_free(path: Path) -> bool | None:
    """Whether nobody holds the lock file ``path`` (None: there is no such file)."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    if (st.st_dev, st.st_ino) in _held:
        return False
    try:
        fd = os.open(path, os.O_RDWR)
    except FileNotFoundError:
        return None
    except OSError:
        return False           # cannot tell (another user's lock): taken as held
    try:
        free = lock_fd(fd, Path(path), block=False)
    finally:
        release_fd(fd)
    return free


@contextlib.contextmanager
def locked(path: Path):
    """Hold an exclusive lock on the file ``path`` (made if missing) for the block;
    the system releases it if the process dies."""
    fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o600)
    try:
        lock_fd(fd, Path(path))
        yield
    finally:
        release_fd(fd)


CLAIMS = ".claims"         # beside the run folders of a sweep: one lock file per key


def claim(folder: Path):
    """The lock that makes one process at a time compute the run ``folder``
    (``.claims/NAME`` beside it): a second one waits, then finds it done."""
    folder = Path(folder)
    (folder.parent / CLAIMS).mkdir(parents=True, exist_ok=True)
    return locked(folder.parent / CLAIMS / folder.name)


# -- staging, recovery and publishing ---------------------------------------------
#
# Beside DIR live only hidden folders, each with a lock its process holds:
#   .DIR.setup-*    being made (renamed once its lock is held; stale after a minute)
#   .DIR.partial-*  a run being built; after an exchange, the displaced old run (no lock file)
#   .DIR.old-*      where the fallback publish moves the old run aside (``run`` inside)

LOCK = ".staging.lock"    # in a staging folder, locked while its process builds it
BASE = ".staging.base"    # in a staging folder: the publication of its target it started from
SETUP_STALE_S = 60.0      # a folder still being set up after this long was left by a kill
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


def _hidden(out: Path, kind: str) -> list[Path]:
    return sorted(out.parent.glob(f".{glob.escape(out.name)}.{kind}-*"))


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
                rename_noreplace(old / "run", out)
        shutil.rmtree(old, ignore_errors=True)
    for old in _hidden(out, "partial"):
        if is_free(old / LOCK) is not False:   # dead, or displaced by an exchange
            shutil.rmtree(old, ignore_errors=True)
    with contextlib.suppress(OSError):
        if out.is_dir() and os.path.exists(out / LOCK) and is_free(out / LOCK):
            (out / LOCK).unlink()              # left by a kill just after an exchange



def _locked_folder(out: Path, kind: str) -> tuple[Path, int]:
    """A fresh hidden folder ``.OUT.<kind>-*`` whose LOCK this process holds.
    Made under another name and renamed once locked: a folder named so is never
    seen before its lock is held, so recover() cannot take a live one. The lock
    file says who holds it, ``BASE`` which publication of ``out`` it started from."""
    setup = Path(tempfile.mkdtemp(prefix=f".{out.name}.setup-", dir=out.parent))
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


def _left(out: Path) -> str:
    return f"{out} keeps its previous content" if out.exists() else f"{out} was not written"


# -- renames ----------------------------------------------------------------------

RENAME_NOREPLACE, RENAME_EXCHANGE = 1, 2
_AT_FDCWD = -100
_SYSCALL = {"x86_64": 316, "aarch64": 276, "i686": 353, "armv7l": 382, "ppc64le": 357,
            "s390x": 347, "riscv64": 276}    # renameat2 where libc lacks it (glibc < 2.28)
UNSUPPORTED = (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP)


def _renameat2_function():
    """libc's renameat2 (or the raw system call), or None off Linux."""
    if sys.platform != "linux":
        return None
    libc = ctypes.CDLL(None, use_errno=True)
    if hasattr(libc, "renameat2"):
        return libc.renameat2
    number = _SYSCALL.get(platform.machine())
    if number is None:
        return None
    return lambda *args: libc.syscall(number, *args)


_renameat2 = _renameat2_function()


def renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)``; False where the system or the file system
    does not offer it (then the caller falls back)."""
    if _renameat2 is None:
        return False
    res = _renameat2(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), ctypes.c_uint(flags))
    if res == 0:
        return True
    err = ctypes.get_errno()
    if err in UNSUPPORTED:
        return False
    raise OSError(err, os.strerror(err), str(src), None, str(dst))


def rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst`` only if ``dst`` does not exist (FileExistsError
    otherwise); without renameat2, os.rename (which fails on a non-empty folder)."""
    if not renameat2(src, dst, RENAME_NOREPLACE):
        if os.path.lexists(dst):
            raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
        os.rename(src, dst)


# -- manifests --------------------------------------------------------------------

UNLISTED = (MANIFEST, LOCK, BASE)  # the files a manifest does not list


def file_entry(path: Path, sync: bool = False) -> dict:
    """Size and sha256 of the file ``path`` (read once; ``sync`` also fsyncs it)."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            digest.update(chunk)
            size += len(chunk)
        if sync:
            os.fsync(fh.fileno())
    return {"size": size, "sha256": digest.hexdigest()}


def listed(folder: Path) -> list[str]:
    """The files under ``folder`` a manifest lists, as relative paths."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*")
                  if p.is_file() and p.name not in UNLISTED and not p.name.endswith(".tmp"))


def seal(folder: Path) -> dict:
    """Make ``folder`` ready to publish: its marker, every file fsynced, then
    its manifest, written last (durably); returns the manifest."""
    write_atomic(folder / MARKER, "written by granchain; replaced whole by the next run\n")
    files = {}
    for name in listed(folder):
        try:
            files[name] = file_entry(folder / name, sync=True)
        except OSError as exc:
            raise named(exc, folder / name) from exc
    manifest = {"algorithm": "sha256", "files": files}
    write_atomic(folder / MANIFEST, json_text(manifest))
    for sub in sorted({(folder / n).parent for n in files}):
        fsync_dir(sub)
    return manifest


def check_manifest(folder: Path) -> list[str] | None:
    """What does not match ``folder``'s manifest: one line per file missing,
    altered (size or hash) or not listed; None if there is no manifest (a folder
    written before manifests existed, or not by publish())."""
    folder = Path(folder)
    try:
        text = (folder / MANIFEST).read_text()
    except FileNotFoundError:
        return None
    except OSError as exc:
        return [f"{MANIFEST}: cannot be read ({exc.strerror})"]
    try:
        files = json.loads(text)["files"]
        entries = {str(k): (int(v["size"]), str(v["sha256"])) for k, v in files.items()}
    except (ValueError, KeyError, TypeError, AttributeError):
        return [f"{MANIFEST}: altered (not a manifest)"]
    found = []
    for name, (size, sha) in sorted(entries.items()):
        path = folder / name
        if not path.is_file():
            found.append(f"{name}: missing")
            continue
        try:
            now = file_entry(path)
        except OSError as exc:
            found.append(f"{name}: cannot be read ({exc.strerror})")
            continue
        if now["size"] != size:
            found.append(f"{name}: altered ({now['size']} bytes, the manifest says {size})")
        elif now["sha256"] != sha:
            found.append(f"{name}: altered (its sha256 differs from the manifest's)")
    found += [f"{name}: not in the manifest" for name in listed(folder) if name not in entries]
    return found


def intact(folder: Path) -> bool:
    """``folder`` has a manifest and matches it."""
    return check_manifest(folder) == []


# -- publishing -------------------------------------------------------------------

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
        rename_noreplace(tmp, out)            # nothing there yet
    except FileExistsError:
        if base == "absent":
            raise _overtaken(out) from None
    else:
        fsync_dir(out.parent)
        (out / LOCK).unlink(missing_ok=True)
        return
    if base is not None and identity(out) != base:
        raise _overtaken(out)
    if renameat2(tmp, out, RENAME_EXCHANGE):  # tmp now holds the old folder, without a lock file
        fsync_dir(out.parent)
        if base is not None and identity(tmp) != base:   # another one published just before
            renameat2(tmp, out, RENAME_EXCHANGE)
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


def save_npz(path: Path, arrays: dict) -> None:
    """NumPy arrays to ``path`` (made durable when its folder is sealed)."""
    try:
        with open(path, "wb") as fh:
            np.savez(fh, **arrays)
    except OSError as exc:
        raise named(exc, path) from exc
