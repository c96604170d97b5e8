"""Atomic, durable outputs: a run is built in a hidden staging folder, sealed
(every file fsynced, then a manifest of names, sizes and sha256 hashes) and
published by one exchange of names, so a folder that exists under its own name
is always complete, and its manifest tells whether it still is. See
docs/durability.md for the promise and what it rests on.

By role: ``formats`` (JSON, CSV, NumPy archives), ``fs`` (files written whole
and durably; the folders granchain may write into), ``locks``, ``manifest``,
``renames`` (renameat2) and ``publish`` (staging, recovery, publishing); the
names every caller needs are here; ``shared`` is the statement of a shared
results folder (``shared.json``: what it keeps and what it leaves out).
"""

from .formats import json_line, json_rows, json_text, plain, read_csv, read_csv_rows, save_npz, write_csv, write_json
from .fs import (DAMAGED, StoreError, check_writable, failure, fsync_dir, keep_aside, named,
                 new_file, replaceable, write_atomic)
from .locks import claim, filesystem, is_free, lock_fd, locked, release_fd
from .manifest import check_manifest, file_entry, intact, listed, seal
from .names import BASE, CLAIMS, CREDENTIALS, LOCK, MANIFEST, MARKER
from .publish import PAUSE_AT, PAUSE_MARKER, identity, publish, recover, staging
from . import shared
from .shared import SHARED

__all__ = ["json_line", "json_rows", "json_text", "plain", "read_csv", "read_csv_rows", "save_npz", "write_csv", "write_json",
           "DAMAGED", "StoreError", "check_writable", "failure", "fsync_dir", "keep_aside", "named",
           "new_file",
           "replaceable", "write_atomic", "claim", "filesystem", "is_free", "lock_fd", "locked",
           "release_fd", "check_manifest", "file_entry", "intact", "listed", "seal", "BASE",
           "CLAIMS", "LOCK", "MANIFEST", "MARKER", "SHARED", "shared", "PAUSE_AT", "PAUSE_MARKER", "identity",
           "publish", "recover", "staging"]
