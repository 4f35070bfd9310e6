"""Every import in the package resolves, the deferred ones inside functions included.

A function-level import is only executed when its path runs; a module that moved
leaves such an import broken until a user reaches it (Identify on an upload did).
This test reads each module's syntax tree and resolves every import statement,
wherever it stands, against the installed package.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "workbench"


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        yield path, ".".join(parts), is_package


def _imports(path: Path, name: str, is_package: bool):
    """(line, module, imported names) of every import statement in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, []
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_package else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module
            yield node.lineno, module, [alias.name for alias in node.names]


MODULES = [m for m in _modules() if not m[1].endswith("__main__")]


@pytest.mark.parametrize("path,name,is_package", MODULES, ids=[m[1] for m in MODULES])
def test_every_import_resolves(path, name, is_package):
    importlib.import_module(name)
    broken = []
    for line, module, names in _imports(path, name, is_package):
        if not module.startswith("workbench"):
            continue
        try:
            target = importlib.import_module(module)
        except ImportError as error:
            broken.append(f"{path.name}:{line}: {module}: {error}")
            continue
        for imported in names:
            if imported == "*" or hasattr(target, imported):
                continue
            try:
                importlib.import_module(f"{module}.{imported}")
            except ImportError:
                broken.append(f"{path.name}:{line}: cannot import {imported!r} from {module}")
    assert not broken, "\n".join(broken)


def test_the_package_has_no_import_circle():
    """Module-level imports between workbench modules form no cycle (deferred ones may not hide one either)."""
    graph = {}
    for path, name, is_package in MODULES:
        graph[name] = {module for _, module, _ in _imports(path, name, is_package)
                       if module.startswith("workbench") and module != name}
        # "from pkg import module" depends on the module, not only the package
        for _, module, names in _imports(path, name, is_package):
            for imported in names:
                if f"{module}.{imported}" in graph or (PACKAGE.parent / (module + "." + imported).replace(
                        ".", "/")).with_suffix(".py").exists():
                    graph[name].add(f"{module}.{imported}")
    packages = {name for _, name, is_package in MODULES if is_package}
    state, stack, cycles = {}, [], []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if nxt in packages:  # a package's __init__ re-exports; its submodules are the real edges
                continue
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)
    assert not cycles, "\n".join(" → ".join(c) for c in cycles)


def test_the_tab_state_imports_no_viser():
    """``workbench.app.state`` is the headless tab state: importing all of it loads no GUI library."""
    names = [name for _, name, _ in MODULES if name.startswith("workbench.app.state")]
    code = "import sys\n" + "".join(f"import {n}\n" for n in names) + "print('viser' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_tab_state_reads_no_controls_or_views():
    """The layers go one way: controls and views read the tab state, never the other way round."""
    names = [name for _, name, _ in MODULES if name.startswith("workbench.app.state")]
    code = ("import sys\n" + "".join(f"import {n}\n" for n in names)
            + "print(sorted(m for m in sys.modules if m.startswith(('workbench.app.views', 'workbench.app.controls'))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_the_numerical_core_imports_no_gui_and_no_plotting():
    """The command line up to reading a log loads no GUI, plotting or fitting library, so a bad file is
    refused at once; the identifiers' libraries load when a method is first asked for."""
    heavy = ('viser', 'control', 'matplotlib', 'scipy.stats', 'scipy.signal', 'scipy.optimize')
    code = ("import sys\nimport workbench.cli.commands, workbench.identification, workbench.data.logio\n"
            "workbench.cli.commands.build_parser()\n"
            f"print(sorted(m for m in {heavy!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_registered_method_resolves():
    """The identifier registry names its functions by module; each one must import and be callable."""
    from workbench import identification

    for name in identification.methods():
        assert callable(identification.get(name)), name


def test_every_subpackage_is_listed_for_installation():
    """pyproject.toml lists the packages (the meshes come from assets/ as workbench.assets); one left
    out would be missing from a ``pip install .`` though every test run from the tree passes."""
    import tomllib

    listed = set(tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {name for _, name, is_package in MODULES if is_package}
    assert found <= listed, sorted(found - listed)
