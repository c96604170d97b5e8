"""Locks that the system releases when their process dies.

flock where the file system has it; POSIX record locks (lockf) where it refuses
flock (some network and cluster file systems); a refusal naming the file system
where it has neither. POSIX locks belong to the process, and closing any
descriptor of the file drops them, so the locks this process holds are
remembered and never reopened."""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from pathlib import Path

from .fs import StoreError, named
from .names import CLAIMS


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



def claim(folder: Path):
    """The lock that makes one process at a time compute the run ``folder``
    (``.claims/NAME`` beside it): a second one waits, then finds it done."""
    folder = Path(folder)
    (folder.parent / CLAIMS).mkdir(parents=True, exist_ok=True)
    return locked(folder.parent / CLAIMS / folder.name)
