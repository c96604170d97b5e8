"""Shared folders: ``granchain share`` states what a results folder keeps and
what it leaves out; ``granchain verify`` checks a copy against it (what git
holds of it: the left-out files absent), and is unchanged for folders without
a statement. Made-up run, sweep and study folders, sealed by the store; and
the repository's own committed results, as a clone holds them."""

import io
import json
import os
import shutil
import subprocess
import tarfile
from pathlib import Path

import pytest

from granchain import store, verify
from granchain.store import shared

ROOT = Path(__file__).resolve().parents[2]
INPUTS = {"grains": 30, "v_impulse": 0.01}
DECK = ("in.granchain", "chain.data", "contact.table", "snapshots.0.0.steps")
DUMPS = ("probes.0.dump", "snapshots.0.dump")


def run_folder(folder: Path, status: str = "engine_error") -> Path:
    """A run folder as ``granchain run`` publishes a failed run: its scene and
    record (agreeing), LAMMPS's log, dumps and deck, sealed with a manifest."""
    with store.staging(folder) as tmp:
        store.write_json(tmp / "scene.json", {"status": status, "inputs": INPUTS})
        store.write_json(tmp / "record.json", {"status": status, "scene": INPUTS})
        (tmp / "log.lammps").write_text("LAMMPS (2 Aug 2023)\n")
        for name in DUMPS + DECK:
            (tmp / name).write_text(f"{name}\n" * 10)
        store.publish(tmp, folder)
    return folder


def sweep_folder(folder: Path) -> Path:
    """A sweep folder: scene k1 stored (it failed), k2 ok in the index but not
    here (as a clone holds it: scenes/ is not committed)."""
    rows = [{"key": "k1", "status": "engine_error", "inputs": INPUTS, "exponents": {}},
            {"key": "k2", "status": "ok", "inputs": INPUTS, "exponents": {}}]
    folder.mkdir()
    store.write_json(folder / "sweep.json", {"scenes": rows})
    store.write_csv(folder / "sweep.csv", [{"key": r["key"], "status": r["status"]} for r in rows],
                    ["key", "status"])
    (folder / "README.md").write_text("# a sweep\n")
    run_folder(folder / "scenes" / "k1")
    return folder


def plain_folder(folder: Path) -> Path:
    """A folder written before manifests (results/dask): a marker and two files."""
    folder.mkdir()
    (folder / store.MARKER).write_text("written by granchain\n")
    store.write_json(folder / "summary.json", {"dask_s": 1.0})
    (folder / "README.md").write_text("# bench\n")
    return folder


def clone(folder: Path, to: Path) -> Path:
    """What a clone holds of a shared ``folder``: the files its statement keeps,
    and the statement."""
    kept = json.loads((folder / store.SHARED).read_text())["kept"]
    for name in [*kept, store.SHARED]:
        (to / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(folder / name, to / name)
    return to


def findings(folder: Path) -> list[str]:
    return verify.check(folder).found


# -- share, then verify ------------------------------------------------------------

def test_a_run_folder_keeps_its_results_and_leaves_out_its_dumps_and_deck(tmp_path, granchain_cli):
    out = run_folder(tmp_path / "run")
    (out / ".staging.lock").write_text("")          # a kill's leftovers: never kept
    (out / ".log.lammps.x1y2.tmp").write_text("")
    res = granchain_cli("share", out)
    assert res.returncode == 0, res.stderr
    assert "5 files kept" in res.stdout and "(2 LAMMPS text dumps, 4 deck files here)" in res.stdout
    doc = json.loads((out / store.SHARED).read_text())
    assert sorted(doc["kept"]) == [".granchain", "log.lammps", "manifest.json", "record.json",
                                   "scene.json"]
    assert doc["kept"]["log.lammps"] == store.file_entry(out / "log.lammps")
    assert {e["pattern"]: e["folders"] for e in doc["left_out"]} == {
        "*.dump": ["."], "in.granchain": ["."], "chain.data": ["."], "contact.table": ["."],
        "snapshots.*.steps": ["."]}
    assert all(e["why"] for e in doc["left_out"]) and set(doc["written_by"]) == {"granchain",
                                                                                  "git_commit"}
    for folder in (out, clone(out, tmp_path / "clone")):
        report = verify.check(folder)
        assert report.found == [] and report.runs == 1 and report.kept == 5
        assert report.left_out == ("2 LAMMPS text dumps", "4 deck files")
    res = granchain_cli("verify", tmp_path / "clone")
    assert res.returncode == 0 and res.stdout == ""
    assert res.stderr == (f"{tmp_path / 'clone'}: intact (1 run folder checked; shared: 5 files "
                          "kept; left out: 2 LAMMPS text dumps, 4 deck files)\n")


def test_a_sweep_folder_leaves_out_its_scenes_and_checks_those_that_are_there(tmp_path,
                                                                              granchain_cli):
    out = sweep_folder(tmp_path / "sweep")
    assert findings(out) == ["scenes/k2: missing (the index says it is ok)"]   # as it always was
    verify.share(out)
    doc = json.loads((out / store.SHARED).read_text())
    assert sorted(doc["kept"]) == ["README.md", "sweep.csv", "sweep.json"]
    assert [(e["pattern"], e["folders"]) for e in doc["left_out"]] == [("scenes/", ["."])]
    report = verify.check(out)
    assert report.found == [] and report.runs == 1
    assert report.left_out == ("2 scene folders under scenes/",)
    copy = clone(out, tmp_path / "clone")
    res = granchain_cli("verify", copy)
    assert res.returncode == 0, res.stdout
    # the scenes it left out that it knows of: the index's ok ones, those there
    assert res.stderr == (f"{copy}: intact (shared: 3 files kept; left out: 1 scene folder "
                          "under scenes/)\n")
    # a scene that is there is checked as it always was
    (out / "scenes" / "k1" / "log.lammps").write_text("edited\n")
    os.remove(out / "scenes" / "k1" / "in.granchain")
    assert sorted(findings(out)) == [
        "scenes/k1/in.granchain: missing",
        "scenes/k1/log.lammps: altered (7 bytes, the manifest says 20)"]


@pytest.mark.parametrize("damage", ["altered", "same size", "removed", "added", "hidden"])
def test_each_file_against_the_statement(tmp_path, damage):
    """One finding per file that is not as shared.json says: altered (in size or
    bytes), missing, or neither kept nor left out; the store's working files are
    not findings."""
    out = plain_folder(tmp_path / "dask")
    verify.share(out)
    assert findings(out) == []          # the statement is its manifest: not "no manifest"
    readme = out / "README.md"
    if damage == "altered":
        readme.write_text("# bench, edited\n")
    elif damage == "same size":
        readme.write_text("# BENCH\n")
    elif damage == "removed":
        readme.unlink()
    elif damage == "added":
        (out / "notes").mkdir()
        (out / "notes" / "todo.txt").write_text("?")
    else:
        for name in (".staging", ".claims", ".sweep.partial-1"):
            (out / name).mkdir()
            (out / name / "x").write_text("")
        for name in (".sweep.lock", ".staging.lock", ".summary.json.abc.tmp"):
            (out / name).write_text("")
    expected = {"altered": ["README.md: altered (16 bytes, shared.json says 8)"],
                "same size": ["README.md: altered (its sha256 differs from shared.json's)"],
                "removed": ["README.md: missing"],
                "added": ["notes/todo.txt: not in shared.json (neither kept nor left out)"],
                "hidden": []}[damage]
    assert findings(out) == expected


def test_a_file_the_manifest_finds_altered_is_one_finding_not_two(tmp_path):
    out = run_folder(tmp_path / "run")
    verify.share(out)
    (out / "log.lammps").write_text("edited\n")
    assert findings(out) == ["log.lammps: altered (7 bytes, the manifest says 20)"]


def test_a_kept_json_or_csv_must_read(tmp_path):
    """A study folder (index.json, its scenes a cache under scenes/) is checked by
    its statement, and its kept JSON and CSV files read."""
    out = tmp_path / "study"
    out.mkdir()
    store.write_json(out / "index.json", {"scenes": [{"key": "k1", "status": "ok"}]})
    store.write_csv(out / "front.csv", [{"depth": 1.0, "speed": 2.0}], ["depth", "speed"])
    run_folder(out / "scenes" / "k1", status="ok")
    verify.share(out)
    report = verify.check(out)
    assert report.found == [] and report.left_out == ("1 scene folder under scenes/",)
    shutil.rmtree(out / "scenes")
    assert verify.check(out).left_out == ("1 scene folder under scenes/",)
    (out / "front.csv").write_text("depth,speed\n1.0\n")
    (out / "index.json").write_text("{")
    verify.share(out)             # shared as it stands: the hashes match, the files do not read
    found = findings(out)
    assert [line.split(" (")[0] for line in found] == ["index.json: does not read",
                                                      "front.csv: does not read"]


def test_a_run_folder_inside_a_shared_folder_is_checked_as_a_run(tmp_path):
    """results/calibration/example: a folder with its own manifest and a run
    folder best/ inside it, whose deck the policy leaves out there too."""
    out = tmp_path / "example"
    with store.staging(out) as tmp:
        store.write_json(tmp / "calibration.json", {"fit": {}})
        run_folder(tmp / "best")
        store.publish(tmp, out)
    verify.share(out)
    doc = json.loads((out / store.SHARED).read_text())
    assert not any(n.endswith(DECK + DUMPS) for n in doc["kept"])
    assert all(e["folders"] == ["best"] for e in doc["left_out"])
    copy = clone(out, tmp_path / "clone")
    report = verify.check(copy)
    assert report.found == [] and report.runs == 2
    assert report.left_out == ("2 LAMMPS text dumps", "4 deck files")
    doc = json.loads((copy / "best" / "scene.json").read_text())
    doc["status"] = "unstable"
    store.write_json(copy / "best" / "scene.json", doc)
    assert "best/scene.json: says status 'unstable', record.json 'engine_error'" in findings(copy)


def test_a_statement_leaves_out_only_what_the_policy_does(tmp_path):
    out = plain_folder(tmp_path / "dask")
    verify.share(out)
    doc = json.loads((out / store.SHARED).read_text())
    doc["left_out"].append({"pattern": "*.json", "folders": ["."]})
    (out / store.SHARED).write_text(json.dumps(doc))
    assert findings(out) == ["shared.json: leaves out '*.json', which granchain's policy does not"]
    (out / store.SHARED).write_text("{")
    assert findings(out)[0].startswith("shared.json: does not read")


# -- without shared.json: as it always was -------------------------------------------

def test_without_a_statement_verify_is_unchanged(tmp_path, granchain_cli):
    out = run_folder(tmp_path / "run")
    os.remove(out / "probes.0.dump")
    assert verify.verify(out) == ([f"{out / 'probes.0.dump'}: missing"], 1)
    res = granchain_cli("verify", out)
    assert res.returncode == 1 and res.stderr == f"{out}: 1 finding in 1 run folder\n"
    plain = plain_folder(tmp_path / "dask")
    assert [line.split(" (")[0] for line in findings(plain)] == ["manifest.json: no manifest"]
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    res = granchain_cli("verify", other)
    assert res.returncode == 2 and "is neither a run folder" in res.stderr


# -- a folder of result folders ------------------------------------------------------

def test_verify_results_checks_every_result_folder_once(tmp_path, granchain_cli):
    results = tmp_path / "results"
    verify.share(run_folder(results / "runs" / "weak"))
    verify.share(sweep_folder(results / "paper"))
    verify.share(plain_folder(results / "dask"))
    res = granchain_cli("verify", results)
    assert res.returncode == 0, res.stdout + res.stderr
    assert res.stderr.splitlines()[-1] == f"{results}: 3 result folders, all intact"
    (results / "dask" / "README.md").write_text("edited\n")
    (results / "stray.txt").write_text("?")
    res = granchain_cli("verify", results)
    assert res.returncode == 1
    assert res.stdout.splitlines() == [
        f"{results / 'stray.txt'}: in no run, sweep or shared folder (no manifest.json, "
        "sweep.json or shared.json says what it is)",
        f"{results / 'dask' / 'README.md'}: altered (7 bytes, shared.json says 8)"]
    assert res.stderr.splitlines()[-1] == f"{results}: 2 findings in 2 of 4 folders"
    assert f"{results / 'paper'}: intact (1 run folder checked" in res.stderr


# -- the repository's own results, as a clone holds them -----------------------------

def _git(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                          timeout=60)


def _no_git():
    return shutil.which("git") is None or _git("rev-parse", "--git-dir").returncode != 0


def test_the_policy_is_what_gitignore_leaves_out_of_the_results():
    """What a shared folder leaves out is what git does not hold, so a clone of
    it holds what it keeps (each pattern tried in a committed folder of its kind)."""
    if _no_git():
        pytest.skip("no git, or not a git checkout")
    where = {"index": "results/paper", "run": "results/runs/weak"}
    for rule in shared.LEFT_OUT:
        name = f"{rule.pattern}k1/record.json" if rule.folder else rule.pattern.replace("*", "0")
        path = f"{where[rule.kind]}/{name}"
        assert _git("check-ignore", "-q", "--no-index", path).returncode == 0, path


def test_the_committed_shared_results_are_intact_in_a_clone(tmp_path):
    """Each folder of results/ that has a shared.json, as the last commit holds it
    (``git archive HEAD``: what a clone gets, whatever the working tree holds
    meanwhile, a job's rerun included), is intact against it: a results folder
    committed without ``granchain share`` fails here."""
    if _no_git():
        pytest.skip("no git, or not a git checkout: the committed files are unknown")
    copy = tmp_path / "clone"
    copy.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", "HEAD", "results"],
                             capture_output=True, check=True).stdout
    tarfile.open(fileobj=io.BytesIO(archive)).extractall(copy, filter="data")
    folders = [f for f in verify.result_folders(copy / "results")[0]
               if (f / store.SHARED).is_file()]
    if not folders:
        pytest.skip("no results folder has a shared.json yet")
    found = {str(f.relative_to(copy)): verify.check(f).found for f in folders}
    assert {k: v for k, v in found.items() if v} == {}


def test_a_folder_shared_meanwhile_is_restated_when_rewritten(tmp_path):
    """Whether a folder is shared is read from the folder each time: one that a
    process saw unshared, then shared, is restated when a job writes it again."""
    from granchain import record
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "record.json").write_text("{}\n")
    assert not record.is_shared(folder) and not record.restate(folder)
    shared.share(folder, record.written_by())
    (folder / "record.json").write_text('{"rewritten": true}\n')
    assert record.is_shared(folder) and record.restate(folder)
    kept = json.loads((folder / store.SHARED).read_text())["kept"]
    assert kept["record.json"] == store.manifest.file_entry(folder / "record.json")


def test_a_killed_sweeps_batch_credentials_are_never_kept(tmp_path):
    """A batch cluster's TLS files live in OUT while its jobs run and go when the
    sweep ends; a SIGKILL leaves them, and sharing OUT must not keep its key."""
    from granchain.jobs import cluster
    out = plain_folder(tmp_path / "sweep")
    left = out / (cluster.CREDENTIALS + "abcd1234")
    left.mkdir()
    (left / "key.pem").write_text("-----BEGIN PRIVATE KEY-----\n")
    doc = verify.share(out)
    assert sorted(doc["kept"]) == [store.MARKER, "README.md", "summary.json"]
    assert findings(out) == []
