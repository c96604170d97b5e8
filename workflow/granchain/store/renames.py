"""Renames that Linux makes atomic in one call: ``renameat2`` with
``RENAME_NOREPLACE`` (never over an existing name) or ``RENAME_EXCHANGE`` (two
names swapped), through libc or the raw system call; False where the system
or the file system has neither, so that callers fall back."""

from __future__ import annotations

import ctypes
import errno
import os
import platform
import sys
from pathlib import Path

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



