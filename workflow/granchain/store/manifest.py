"""Manifests: every file of a published folder with its size and sha256,
written last, so that a folder tells whether it is still what was published."""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from .formats import json_text
from .fs import fsync_dir, named, write_atomic
from .names import BASE, LOCK, MANIFEST, MARKER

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
    write_atomic(folder / MANIFEST, json_text(manifest), sync=True)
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
    found = compare(folder, entries, "the manifest")
    found += [f"{name}: not in the manifest" for name in listed(folder) if name not in entries]
    return found


def compare(folder: Path, entries: dict, source: str) -> list[str]:
    """Each file of ``entries`` (relative path -> (size, sha256)) that is missing
    from ``folder``, cannot be read or is altered, one line each; ``source``
    names what lists them (``the manifest``)."""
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
            found.append(f"{name}: altered ({now['size']} bytes, {source} says {size})")
        elif now["sha256"] != sha:
            found.append(f"{name}: altered (its sha256 differs from {source}'s)")
    return found


def intact(folder: Path) -> bool:
    """``folder`` has a manifest and matches it."""
    return check_manifest(folder) == []

