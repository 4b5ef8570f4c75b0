"""The package's modules import each other without a circle (layers import only the layers below them).

The graph is read from the sources with :mod:`ast`: every ``import`` and ``from ... import`` of the package,
at module level or inside a function, is an edge from the importing module to the imported one (``from
pkg import name`` goes to the submodule ``pkg.name`` when there is one, else to ``pkg``'s ``__init__``).
Imports under ``if TYPE_CHECKING:`` are annotations only and are left out.
"""

from __future__ import annotations

import ast
import os

import pytest

import explauto_bimanual

PACKAGE = "explauto_bimanual"
ROOT = os.path.dirname(os.path.abspath(explauto_bimanual.__file__))


def package_modules(root=ROOT, package=PACKAGE):
    """``{module name: source path}`` of every module of the package."""
    modules = {}
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if os.path.exists(os.path.join(dirpath, d, "__init__.py")))
        rel = os.path.relpath(dirpath, root)
        prefix = package if rel == "." else package + "." + rel.replace(os.sep, ".")
        for name in sorted(filenames):
            if name.endswith(".py"):
                modules[prefix if name == "__init__.py" else prefix + "." + name[:-3]] = os.path.join(dirpath, name)
    return modules


def _is_type_checking(test):
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_imports(tree):
    """Import nodes anywhere in ``tree`` except under ``if TYPE_CHECKING:``."""
    found = []

    def visit(node):
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def import_graph(modules, package=PACKAGE):
    """``{module: set of package modules it imports}``."""
    graph = {}
    for module, path in modules.items():
        with open(path, encoding="utf-8") as f:
            tree = ast.parse(f.read(), filename=path)
        is_package = os.path.basename(path) == "__init__.py"
        edges = set()
        for node in _runtime_imports(tree):
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            else:
                if node.level:
                    base = module.split(".") if is_package else module.split(".")[:-1]
                    base = base[: len(base) - (node.level - 1)]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                targets = []
                for alias in node.names:
                    sub = source + "." + alias.name
                    targets.append(sub if sub in modules else source)
            for target in targets:
                while target and target not in modules and target.startswith(package + "."):
                    target = target.rsplit(".", 1)[0]  # `import pkg.mod.Class`-style names: the module
                if target in modules and target != module:
                    edges.add(target)
        graph[module] = edges
    return graph


def find_cycle(graph):
    """One import circle as a list of modules (first == last), or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        stack.pop()
        state[node] = "done"
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def test_the_package_has_no_import_circle():
    modules = package_modules()
    assert {"explauto_bimanual.study", "explauto_bimanual.reporting", "explauto_bimanual.experiments.base"} <= \
        set(modules)
    graph = import_graph(modules)
    cycle = find_cycle(graph)
    assert cycle is None, "import circle: " + " -> ".join(cycle)


def test_reporting_never_imports_the_study():
    graph = import_graph(package_modules())
    assert "explauto_bimanual.reporting" in graph["explauto_bimanual.study"]
    assert not graph["explauto_bimanual.reporting"] & {"explauto_bimanual.study", "explauto_bimanual.sweep",
                                                       "explauto_bimanual.cli"}


@pytest.mark.parametrize("source, expected", [
    ({"a.py": "from pkg import b\n", "b.py": "def f():\n    from pkg.a import x\n"}, ["pkg.a", "pkg.b", "pkg.a"]),
    ({"a.py": "from . import b\n", "b.py": "import pkg.c.d\n", "c/__init__.py": "", "c/d.py": "from ..a import x\n"},
     ["pkg.a", "pkg.b", "pkg.c.d", "pkg.a"]),
    ({"a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.b import B\n",
      "b.py": "from pkg.a import A\n"}, None),
    ({"a.py": "from .b import thing\n", "b.py": "import os\n"}, None),
])
def test_the_cycle_finder_sees_function_level_relative_and_submodule_imports(source, expected, tmp_path):
    root = tmp_path / "pkg"
    root.mkdir()
    (root / "__init__.py").write_text("")
    for name, text in source.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    assert find_cycle(import_graph(package_modules(str(root), "pkg"), "pkg")) == expected
