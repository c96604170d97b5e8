"""The package's shape, as a maintainer relies on it: an import graph without
cycles whose every import resolves, small modules that leave the process
alone, one task runner, engines picked in the registry."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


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
