"""The package's layers: no import circles, and the scenario package below the algorithms.

Every ``import`` and ``from ... import`` of a swarmpath module counts, those inside
functions too (a lazy import hides a circle from Python, not from the reader).
"""

import ast
import collections
from pathlib import Path

import swarmpath

ROOT = Path(swarmpath.__file__).parent
#: Deliberate: ``swarmpath.verify`` (the module) is callable as the API's ``verify``.
ALLOWED = {("swarmpath.verify", "swarmpath.api")}


def module_graph() -> dict[str, set[str]]:
    mods = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph = collections.defaultdict(set)
    for name, path in mods.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("swarmpath"):
                for alias in node.names:
                    sub = f"{node.module}.{alias.name}"
                    graph[name].add(sub if sub in mods else node.module)
            elif isinstance(node, ast.Import):
                graph[name].update(a.name for a in node.names if a.name in mods)
        graph[name] -= {name, "swarmpath"}  # the package's own lazy names are not a layer
        graph[name] = {t for t in graph[name] if (name, t) not in ALLOWED}
    return graph


def reachable(graph, start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for nxt in graph.get(todo.pop(), ()):
            if nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    return seen


def test_no_import_circles():
    graph = module_graph()
    circles = sorted((a, b) for a in graph for b in graph[a] if a in reachable(graph, b))
    assert not circles, f"imports on a circle: {circles}"


def test_the_scenario_package_imports_no_algorithm():
    graph = module_graph()
    # the start's feasibility is judged by the checker when a file is loaded (FORMATS.md)
    allowed = {"swarmpath.errors", "swarmpath.geometry.feasibility"}
    below = {t for name in graph if name.startswith("swarmpath.scenario") for t in graph[name]
             if not t.startswith("swarmpath.scenario")}
    assert below <= allowed, below - allowed


def test_the_graph_sees_imports():
    # the oracle of the tests above: it must find what is plainly there
    graph = module_graph()
    assert "swarmpath.scenario.io" in graph["swarmpath.cli"]
    assert "swarmpath.pipeline" in graph["swarmpath.api"]


def test_lazily_exported_names_are_never_shadowed_by_their_modules():
    # swarmpath.simulation loads its names on first use; once a submodule is imported,
    # Python binds the package attribute of the submodule's name to the module.
    import importlib
    import types

    import swarmpath.simulation as simulation

    for module in {m for m in simulation._HOME.values()}:
        importlib.import_module(f"swarmpath.simulation.{module}")
    for name in simulation.__all__:
        assert not isinstance(getattr(simulation, name), types.ModuleType), name
