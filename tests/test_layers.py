"""The package's layers: no import circles, and the scenario package below the algorithms.

Every ``import`` and ``from ... import`` of a swarmpath module counts, those inside
functions too (a lazy import hides a circle from Python, not from the reader).
"""

import ast
import collections
from pathlib import Path

import swarmpath

ROOT = Path(swarmpath.__file__).parent
#: The layers, lowest first (docs/architecture.md): a module imports its own package and the
#: layers below it, never one above or beside it.
LAYERS = (
    ("errors",), ("files",), ("scenario",), ("plans",), ("geometry",), ("metrics",), ("stats",),
    ("planning", "smoothing", "optimisation"), ("pipeline",), ("timing",), ("verification", "plots"),
    ("simulation",), ("replay",), ("missions",), ("export",), ("api",), ("experiments",), ("cli",), ("__main__",),
)
LAYER = {f"swarmpath.{name}": k for k, names in enumerate(LAYERS) for name in names}


def module_graph() -> dict[str, set[str]]:
    mods = {}
    for path in ROOT.rglob("*.py"):
        # modules only: export/scripts holds scripts copied into exports, not a package
        if not all((folder / "__init__.py").exists() for folder in path.parents if folder.is_relative_to(ROOT)):
            continue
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


def package(module: str) -> str:
    return ".".join(module.split(".")[:2])


def test_every_module_has_a_layer():
    packages = {package(m) for m in module_graph() if m != "swarmpath"}  # the root's lazy names load any layer
    assert packages <= set(LAYER), packages - set(LAYER)


def upward_imports(graph) -> list[tuple[str, str]]:
    return sorted((a, b) for a in graph if a != "swarmpath" for b in graph[a]
                  if package(a) != package(b) and LAYER[package(b)] >= LAYER[package(a)])


def test_imports_point_down_the_layers():
    upward = upward_imports(module_graph())
    assert not upward, f"imports of a layer above or beside: {upward}"


def test_the_layer_test_sees_upward_and_sideways_imports():
    assert upward_imports({"swarmpath.scenario.io": {"swarmpath.geometry.feasibility"}})
    assert upward_imports({"swarmpath.simulation.run": {"swarmpath.replay.frames"}})
    assert not upward_imports({"swarmpath.api": {"swarmpath.pipeline", "swarmpath.api"}})


def test_the_scenario_package_imports_no_algorithm():
    graph = module_graph()
    # whether the start is feasible is the checker's to say, above (pipeline.check_start)
    allowed = {"swarmpath.errors", "swarmpath.files"}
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


def test_no_exported_name_is_shadowed_by_a_module():
    # ``swarmpath.verify`` is the API's function; once every submodule is imported, each
    # name of the package's API is still what the API says, never a module.
    import importlib
    import types

    for name in module_graph():
        if name != "swarmpath.__main__":  # it runs the command line
            importlib.import_module(name)
    for name in swarmpath.__all__:
        assert not isinstance(getattr(swarmpath, name), types.ModuleType), name


def test_no_api_name_is_also_a_module_of_the_package():
    from swarmpath import api

    modules = {name.split(".")[1] for name in module_graph() if name.count(".") >= 1}
    assert not set(api.__all__) & modules, set(api.__all__) & modules


def test_the_package_exports_every_function_of_the_api():
    from swarmpath import api

    assert {name for name in api.__all__ if name != "PlanLike"} <= set(swarmpath.__all__)
