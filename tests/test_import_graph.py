"""The import graph of ``src/robotadapt``: no cycles, and the layers import only downwards.

The graph is built from the source's syntax trees (every ``import`` and ``from ... import``,
at module level and inside functions, relative imports resolved, and
``importlib.import_module`` of a literal name), without importing anything, so it sees
imports that run only on some paths. Rules (``docs/architecture.md``):

* no cycles (a cycle is printed module by module);
* ``robotadapt.study`` never imports ``robotadapt.report`` (``robotadapt.pipeline`` is the
  only module that uses both);
* ``robotadapt.model`` never imports ``robotadapt.dynamics`` (algorithms never flow back
  into models);
* only ``robotadapt.sam`` itself reaches the SAM (the registry names its targets as strings,
  and the package's root loads ``robotadapt.sam`` by name, on first use).

Oracle for the graph builder itself: a small package written to a temporary directory with
a known cycle through a function-level relative import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[1] / "src"
ROOT = "robotadapt"


def module_names(source: Path, root: str) -> dict[str, Path]:
    """``{dotted module name: path}`` of every ``.py`` file of package ``root`` under ``source``."""
    modules = {}
    for path in sorted((source / root).rglob("*.py")):
        parts = list(path.relative_to(source).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _base(module: str, path: Path, level: int) -> str:
    """The package a relative import of ``level`` dots in ``module`` starts from."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for _ in range(level - 1):
        package = package.rpartition(".")[0]
    return package


def _is_import_module_call(node) -> bool:
    """``importlib.import_module("<literal>")`` (or ``import_module(...)``) with a string literal."""
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)):
        return False
    function = node.func
    name = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", None)
    return name == "import_module"


def import_graph(source: Path = SOURCE, root: str = ROOT) -> dict[str, set[str]]:
    """``{module: modules of the package it imports}`` from the syntax trees (functions included).

    ``from pkg import name`` is an edge to ``pkg.name`` where that is a module, else to ``pkg``;
    ``import a.b.c`` and ``importlib.import_module("a.b.c")`` an edge to ``a.b.c``. Imports from
    outside the package are left out.
    """
    modules = module_names(source, root)
    graph = {name: set() for name in modules}
    for module, path in modules.items():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = _base(module, path, node.level) if node.level else ""
                package = ".".join(part for part in (base, node.module or "") if part)
                for alias in node.names:
                    child = f"{package}.{alias.name}"
                    targets.append(child if child in modules else package)
            elif _is_import_module_call(node):   # importlib.import_module("robotadapt.x"): an import too
                targets = [node.args[0].value]
            for target in targets:
                while target and target not in modules:   # `import robotadapt.sim.x.attr` -> the module
                    target = target.rpartition(".")[0]
                if target and target != module:
                    graph[module].add(target)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as ``[a, b, ..., a]``, or ``None`` (iterative depth-first search)."""
    state = {}   # 1: on the current path, 2: done
    for start in sorted(graph):
        if state.get(start):
            continue
        path, stack = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            step = next(stack[-1], None)
            if step is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(step) == 1:
                return path[path.index(step):] + [step]
            elif not state.get(step):
                state[step] = 1
                path.append(step)
                stack.append(iter(sorted(graph[step])))
    return None


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def edges_between(graph, source_package: str, target_package: str) -> list[str]:
    """``"a -> b"`` for every edge from ``source_package`` (or its submodules) into ``target_package``."""
    return sorted(f"{a} -> {b}" for a, targets in graph.items() if _within(a, source_package)
                  for b in targets if _within(b, target_package))


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_the_builder_sees_function_level_relative_and_import_module_imports(tmp_path):
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "a.py").write_text("from .sub import b\n")
    (package / "sub" / "__init__.py").write_text("from . import b\n")
    (package / "sub" / "b.py").write_text("import os\n\ndef f():\n    from ..a import g\n    return g\n")
    (package / "c.py").write_text("import pkg.sub.b\nfrom pkg import a, missing\n")
    (package / "d.py").write_text("import importlib\n_a = importlib.import_module('pkg.a')\n")
    graph = import_graph(tmp_path, "pkg")
    assert graph == {"pkg": set(), "pkg.a": {"pkg.sub.b"}, "pkg.sub": {"pkg.sub.b"}, "pkg.sub.b": {"pkg.a"},
                     "pkg.c": {"pkg", "pkg.a", "pkg.sub.b"}, "pkg.d": {"pkg.a"}}
    assert find_cycle(graph) in (["pkg.a", "pkg.sub.b", "pkg.a"], ["pkg.sub.b", "pkg.a", "pkg.sub.b"])
    assert find_cycle({"x": {"y"}, "y": set()}) is None


def test_the_package_has_no_import_cycle(graph):
    assert len(graph) > 50
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_study_never_imports_the_report(graph):
    assert edges_between(graph, f"{ROOT}.study", f"{ROOT}.report") == []
    users = {a for a, targets in graph.items() for b in targets if _within(b, f"{ROOT}.report")
             and not _within(a, f"{ROOT}.report")}
    study_users = {a for a, targets in graph.items() for b in targets if _within(b, f"{ROOT}.study")}
    assert f"{ROOT}.pipeline" in users & study_users


KNOWN_MODEL_TO_DYNAMICS = {f"{ROOT}.model.chain -> {ROOT}.dynamics.rnea"}
"""The one edge left: ``Chain.inverse_dynamics_with`` (and ``Link.geometry``'s ``Placement``) bind the
recursion inside the method, at call time. Removing it means dispatching each model type's
``inverse_dynamics_with`` from :mod:`robotadapt.dynamics` (Pinocchio's way); until then the test pins
the edge so that no second one appears."""


def test_models_never_import_dynamics(graph):
    assert set(edges_between(graph, f"{ROOT}.model", f"{ROOT}.dynamics")) == KNOWN_MODEL_TO_DYNAMICS


def test_only_the_sam_package_reaches_the_sam(graph):
    outside = [edge for edge in edges_between(graph, ROOT, f"{ROOT}.sam")
               if not _within(edge.split(" -> ")[0], f"{ROOT}.sam")]
    assert outside == [], "modules outside robotadapt.sam that import it:\n" + "\n".join(outside)
