"""What ``pip install .`` puts on a machine: the package ``granchain`` and its
console script, and no top-level ``workflow`` module (a name two PyPI packages
also install)."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_the_wheel_holds_granchain_only(tmp_path):
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(ROOT),
                          "-w", str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    (wheel,) = tmp_path.glob("granchain-*.whl")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        tops = {n.split("/")[0] for n in names}
        entry = next(n for n in names if n.endswith("entry_points.txt"))
        scripts = z.read(entry).decode()
    assert tops == {"granchain", wheel.name.split("-")[0] + "-" + wheel.name.split("-")[1]
                    + ".dist-info"}
    assert "granchain = granchain.cli:main" in scripts
    for sub in ("model", "engines", "analysis", "jobs"):
        assert f"granchain/{sub}/__init__.py" in names


def test_module_and_version_from_the_command_line():
    from importlib.metadata import version
    res = subprocess.run([sys.executable, "-m", "granchain", "--version"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.strip() == f"granchain {version('granchain')}"
    res = subprocess.run([sys.executable, "-m", "granchain", "--help"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0
    for command in ("run", "deck", "sweep", "reproduce", "bench", "stress"):
        assert command in res.stdout


# -- the package's shape: what a maintainer relies on --------------------------------

PACKAGE = ROOT / "workflow" / "granchain"
MAX_LINES = 600
# the ways of running an engine; outside engines/ only the registry hands them out
ENGINE_INTERNALS = ("granchain.engines.lammps.engine", "granchain.engines.lammps.session",
                    "granchain.engines.lammps.executable", "granchain.engines.reference.engine",
                    "granchain.engines.reference.driver")


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return out


def _imports(name: str, path: Path, modules: dict) -> tuple[set[str], list[str]]:
    """The package's modules that ``name`` imports anywhere in its body (lazy
    imports included), and the package imports that resolve to no module."""
    import ast
    here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    deps, unresolved = set(), []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(here[:len(here) - node.level + 1] + ([node.module] if node.module else [])) \
                if node.level else node.module
            if not base.startswith("granchain"):
                continue
            for alias in node.names:
                target = f"{base}.{alias.name}"
                if target in modules:
                    deps.add(target)
                elif base in modules:
                    deps.add(base)
                else:
                    unresolved.append(f"{name}: from {base} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("granchain"):
                    (deps.add if alias.name in modules else unresolved.append)(alias.name)
    return deps - {name}, unresolved


def test_the_import_graph_has_no_cycle_and_every_import_resolves():
    modules = _modules()
    graph, unresolved = {}, []
    for name, path in modules.items():
        graph[name], missing = _imports(name, path, modules)
        unresolved += missing
    assert unresolved == []
    # depth-first search for a back edge; a cycle is reported as its path
    state, cycles = {}, []

    def visit(node, trail):
        state[node] = "open"
        for dep in sorted(graph[node]):
            if state.get(dep) == "open":
                cycles.append(trail[trail.index(dep):] + [dep])
            elif dep not in state:
                visit(dep, trail + [dep])
        state[node] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert cycles == []


def test_modules_are_small_and_leave_the_process_alone():
    sizes = {str(p.relative_to(PACKAGE)): len(p.read_text().splitlines())
             for p in PACKAGE.rglob("*.py")}
    assert {k: v for k, v in sizes.items() if v > MAX_LINES} == {}
    for path in PACKAGE.rglob("*.py"):
        assert "chdir" not in path.read_text(), path


def test_one_task_runner_and_engines_picked_in_the_registry():
    modules = _modules()
    loops = sorted(name for name, path in modules.items()
                   if "as_completed(" in path.read_text())
    assert loops == ["granchain.jobs.tasks"]
    for name, path in modules.items():
        if name.startswith("granchain.engines"):
            continue
        deps, _ = _imports(name, path, modules)
        assert not deps & set(ENGINE_INTERNALS), (name, deps & set(ENGINE_INTERNALS))
