"""Shared folders: ``shared.json`` says what a results folder kept in git (or
copied, or archived) holds, so that a copy can be checked: every file it keeps
with its size and sha256, what it leaves out and why, and which granchain wrote
the statement. ``granchain share DIR`` writes it; ``granchain verify DIR``
checks a copy against it (``verify.check``).

What a shared folder leaves out is one policy, ``LEFT_OUT``, applied to every
folder under it (sub-folders included) by what that folder is: a sweep's or a
study's scene folders, a cache its command rebuilds; a run folder's LAMMPS
dumps and deck, read into its arrays or written again from its inputs. The
statement records each pattern with the folders it applies in, so a copy
without those files is still whole. The store's working files (``HIDDEN``:
staging folders, claims, locks, temporary files) are never kept.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import json
import os
from pathlib import Path

from .formats import json_text
from .fs import write_atomic
from .manifest import compare, file_entry
from .names import BASE, CLAIMS, CREDENTIALS, WORK

SHARED = "shared.json"
ROOT = "."                 # the shared folder itself, in a rule's ``folders``


@dataclasses.dataclass(frozen=True)
class Rule:
    """One pattern a shared folder leaves out: a file name (``fnmatch``), or a
    folder's name ending in ``/`` (the folder and all it holds), in the
    folders of ``kind``; ``what`` counts it (``{s}``: the plural's s), ``why``
    is what a reader needs to know to do without it."""

    pattern: str
    kind: str
    what: str
    why: str

    @property
    def folder(self) -> bool:
        return self.pattern.endswith("/")

    def matches(self, name: str) -> bool:
        return name == self.pattern[:-1] if self.folder else fnmatch.fnmatchcase(name, self.pattern)


# The folders a rule applies in, by what is in them.
KINDS = {"index": "a sweep or study folder (sweep.json, index.json or scenes/ in it)",
         "run": "a run folder (scene.json or record.json in it)"}
_DECK = ("the LAMMPS deck: `granchain run` (or `granchain deck`) writes it again from the "
         "scene's inputs, which scene.json holds")
LEFT_OUT = (
    Rule("scenes/", "index", "scene folder{s} under scenes/",
         "the per-scene run folders, a cache: the command that wrote the index (`granchain "
         "reproduce`, `asymptotics`, `spectra` or `sweep`) rebuilds them (each scene's results "
         "are in the index)"),
    Rule("*.dump", "run", "LAMMPS text dump{s}",
         "LAMMPS's text dumps, read into the run's arrays (probes.npz, snapshots.npz, "
         "trajectory.npz)"),
    Rule("in.granchain", "run", "deck file{s}", _DECK),
    Rule("chain.data", "run", "deck file{s}", _DECK),
    Rule("contact.table", "run", "deck file{s}", _DECK),
    Rule("snapshots.*.steps", "run", "deck file{s}", _DECK),
)
# The store's working files and folders, in and beside what it publishes: never kept.
# A killed sweep's batch credentials (their private key) are never kept either.
HIDDEN = (WORK, CLAIMS, BASE, "*.lock", "*.tmp", ".*.partial-*", ".*.old-*", ".*.setup-*",
          CREDENTIALS + "*")


def tally(left: dict[Rule, set]) -> tuple[str, ...]:
    """What is left out, counted by what it is, in the order of ``LEFT_OUT``:
    ``("61 scene folders under scenes/",)``, ``("16 LAMMPS text dumps", "21 deck files")``."""
    counts: dict[str, int] = {}
    for rule in LEFT_OUT:
        if left.get(rule):
            counts[rule.what] = counts.get(rule.what, 0) + len(left[rule])
    return tuple(f"{n} {what.format(s='s' * (n != 1))}" for what, n in counts.items())


def hidden(name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, p) for p in HIDDEN)


def _kinds(files: list[str], dirs: list[str]) -> set[str]:
    """What a folder holding ``files`` and ``dirs`` is, for ``LEFT_OUT``."""
    kinds = set()
    if {"sweep.json", "index.json"} & set(files) or "scenes" in dirs:
        kinds.add("index")
    if {"scene.json", "record.json"} & set(files):
        kinds.add("run")
    return kinds


@dataclasses.dataclass(frozen=True)
class Survey:
    """What is under a folder, given the rules that apply in each sub-folder:
    ``files``, the files not left out (relative paths, sorted); ``left_out``,
    per rule, the items it leaves out that are here (a file, or each entry of a
    left-out folder: a sweep's scene folder)."""

    files: list[str]
    left_out: dict[Rule, set[str]]


def survey(folder: Path, rules_in) -> Survey:
    """Walk ``folder`` (never into hidden or left-out folders); ``rules_in(rel,
    files, dirs)`` gives the rules that apply in the sub-folder ``rel``."""
    files, left = [], {}
    for top, dirs, names in os.walk(folder):
        rel = os.path.relpath(top, folder)
        dirs[:] = sorted(d for d in dirs if not hidden(d))
        names = [n for n in names if not hidden(n)]
        rules = rules_in(rel, names, dirs)

        def path(name):
            return name if rel == ROOT else f"{rel}/{name}"

        for d in list(dirs):
            rule = next((r for r in rules if r.folder and r.matches(d)), None)
            if rule is not None:
                dirs.remove(d)
                left.setdefault(rule, set()).update(
                    f"{path(d)}/{e}" for e in os.listdir(Path(top) / d) if not hidden(e))
        for n in sorted(names):
            rule = next((r for r in rules if not r.folder and r.matches(n)), None)
            if rule is not None:
                left.setdefault(rule, set()).add(path(n))
            elif path(n) != SHARED:
                files.append(path(n))
    return Survey(sorted(files), left)


def statement(folder: Path, written_by: dict) -> dict:
    """``shared.json`` for ``folder`` as it stands: ``LEFT_OUT`` applied to
    every folder under it, and every other file's size and sha256."""
    folder = Path(folder)
    applies: dict[Rule, list[str]] = {}

    def rules_in(rel, files, dirs):
        kinds = _kinds(files, dirs)
        rules = [r for r in LEFT_OUT if r.kind in kinds]
        for r in rules:
            applies.setdefault(r, []).append(rel)
        return rules

    found = survey(folder, rules_in)
    return {
        "shared": "what this folder keeps (each file's size and sha256) and what it leaves out, "
                  "and why; written by `granchain share`, checked by `granchain verify`",
        "written_by": written_by,
        "algorithm": "sha256",
        "left_out": [{"pattern": r.pattern, "in": KINDS[r.kind], "folders": sorted(applies[r]),
                      "what": r.what.format(s="s"), "why": r.why}
                     for r in LEFT_OUT if r in applies],
        "kept": {name: file_entry(folder / name) for name in found.files},
    }


def share(folder: Path, written_by: dict) -> dict:
    """Declare ``folder`` shared as it stands: write ``folder/shared.json``
    (``statement``) whole; returns it."""
    doc = statement(folder, written_by)
    write_atomic(Path(folder) / SHARED, json_text(doc))
    return doc


@dataclasses.dataclass(frozen=True)
class Statement:
    """A shared folder's ``shared.json`` as read: ``kept`` (path: (size,
    sha256)), ``rules`` (each rule with the folders it applies in)."""

    kept: dict[str, tuple[int, str]]
    rules: tuple[tuple[Rule, frozenset[str]], ...]

    def rules_in(self, rel: str, *_) -> list[Rule]:
        return [r for r, where in self.rules if rel in where]

    def leaves_out(self, path: str) -> Rule | None:
        """The rule that leaves out the file or folder ``path`` (relative), if any."""
        parts = path.split("/")
        for i, name in enumerate(parts):
            rel = "/".join(parts[:i]) or ROOT
            for r in self.rules_in(rel):
                if r.matches(name) and (r.folder or i == len(parts) - 1):
                    return r
        return None

    def item(self, path: str) -> str:
        """What ``path`` counts as among what is left out: itself, or the entry
        of the left-out folder it is in (``scenes/<key>``)."""
        parts = path.split("/")
        for i in range(len(parts) - 1):
            rule = self.leaves_out("/".join(parts[:i + 1]))
            if rule is not None and rule.folder:
                return "/".join(parts[:i + 2])
        return path


def parse(doc: dict) -> tuple[Statement | None, list[str]]:
    """The statement a ``shared.json`` document makes, and what is wrong with it:
    not a statement, or a pattern that is no rule of ``LEFT_OUT`` (a statement
    leaves out only what the policy does)."""
    try:
        kept = {str(k): (int(v["size"]), str(v["sha256"])) for k, v in doc["kept"].items()}
        given = [(e["pattern"], frozenset(str(f) for f in e["folders"])) for e in doc["left_out"]]
    except (KeyError, TypeError, ValueError, AttributeError):
        return None, [f"{SHARED}: altered (not a shared folder's statement)"]
    policy = {r.pattern: r for r in LEFT_OUT}
    found = [f"{SHARED}: leaves out {p!r}, which granchain's policy does not"
             for p, _ in given if p not in policy]
    return Statement(kept, tuple((policy[p], where) for p, where in given if p in policy)), found


def read(folder: Path) -> tuple[Statement | None, list[str]]:
    """``folder``'s statement (None without one, or one that does not read),
    and what is wrong with it (``parse``)."""
    try:
        doc = json.loads((Path(folder) / SHARED).read_text())
    except FileNotFoundError:
        return None, []
    except (OSError, ValueError) as exc:
        return None, [f"{SHARED}: does not read ({exc})"]
    return parse(doc)


def check(folder: Path, st: Statement) -> tuple[list[str], Survey]:
    """What does not match ``st`` in ``folder``: each kept file missing or
    altered (size, sha256), each file neither kept nor left out; and what is
    there (``survey``)."""
    folder = Path(folder)
    here = survey(folder, st.rules_in)
    found = compare(folder, st.kept, SHARED)
    found += [f"{name}: not in {SHARED} (neither kept nor left out)"
              for name in here.files if name not in st.kept]
    return found, here
