"""The package's layers import downward only (issue 17): every module of ``deltamix`` is parsed
(imports inside functions and ``TYPE_CHECKING`` blocks included) and its imports of other
modules of the package checked for (a) cycles, (b) the layer order

    system < theory < engines < sweeps < paper < cli

(a module never imports one of a later layer) and (c) imports of ``deltamix.cli``, which only
the command's own modules and the ``python -m deltamix`` entry point may make. The checker is
also run on a small package built to break each rule, so that it is seen to fail."""

import ast
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Dict, List, Set

import pytest

import deltamix

PACKAGE = "deltamix"
ROOT = Path(deltamix.__file__).parent

#: The layers, lowest first: a module's layer is that of the first listed prefix it starts with
#: (the package itself, ``system``, ``_files`` and the compiled ``_core`` are the lowest).
LAYERS = ["system", "theory", "engines", "sweeps", "paper", "cli"]
#: Modules that run the command and are imported by nothing: allowed to import the CLI.
ENTRY_POINTS = {"__main__"}


def modules_of(root: Path, package: str) -> Dict[str, Path]:
    """Every module of the package under ``root``, by dotted name (a package is its __init__)."""
    modules = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join([package] + parts)] = path
    return modules


def _is_package(name: str, modules: Dict[str, Path]) -> bool:
    return modules[name].name == "__init__.py"


def imports_of(name: str, modules: Dict[str, Path], package: str) -> Set[str]:
    """The modules of the package that module ``name`` imports, anywhere in its body: ``import``,
    ``from … import …`` (a name that is a submodule counts as that submodule), and
    ``importlib.import_module``/``__import__`` of a literal name."""
    tree = ast.parse(modules[name].read_text(encoding="utf-8"), filename=str(modules[name]))
    here = name if _is_package(name, modules) else name.rsplit(".", 1)[0]
    found: Set[str] = set()

    def add(target: str) -> None:
        # The deepest module of the package that the dotted target names (attributes dropped).
        while target and target not in modules:
            target = target.rpartition(".")[0]
        if target and target.split(".")[0] == package:
            found.add(target)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")
                base = base[: len(base) - (node.level - 1)]
                base_name = ".".join(base + ([node.module] if node.module else []))
            else:
                base_name = node.module or ""
            for alias in node.names:
                submodule = f"{base_name}.{alias.name}"
                add(submodule if submodule in modules else base_name)
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            function = node.func
            called = function.attr if isinstance(function, ast.Attribute) else getattr(function, "id", "")
            if called in ("import_module", "__import__"):
                add(node.args[0].value)
    found.discard(name)
    return found


def import_graph(root: Path, package: str) -> Dict[str, Set[str]]:
    modules = modules_of(root, package)
    return {name: imports_of(name, modules, package) for name in modules}


def cycles(graph: Dict[str, Set[str]]) -> List[List[str]]:
    """The import cycles: strongly connected components of more than one module (Tarjan)."""
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    stack: List[str] = []
    on_stack: Set[str] = set()
    found: List[List[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for target in sorted(graph.get(node, ())):
            if target not in index:
                visit(target)
                low[node] = min(low[node], low[target])
            elif target in on_stack:
                low[node] = min(low[node], index[target])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def layer_of(name: str, package: str) -> int:
    parts = name.split(".")[1:]
    if not parts or parts[0] in ("system", "_files", "_core"):
        return 0
    if parts[0] in ENTRY_POINTS:
        return len(LAYERS)
    if parts[0] not in LAYERS:
        raise AssertionError(f"{name}: in no layer ({', '.join(LAYERS)}); add it to one")
    return LAYERS.index(parts[0])


def upward_imports(graph: Dict[str, Set[str]], package: str) -> List[str]:
    return sorted(f"{source} ({LAYERS[min(layer_of(source, package), len(LAYERS) - 1)]}) imports {target} "
                  f"({LAYERS[layer_of(target, package)]})"
                  for source, targets in graph.items() for target in targets
                  if layer_of(target, package) > layer_of(source, package))


def imports_of_cli(graph: Dict[str, Set[str]], package: str) -> List[str]:
    cli = f"{package}.cli"
    return sorted(f"{source} imports {target}" for source, targets in graph.items() for target in targets
                  if (target == cli or target.startswith(cli + "."))
                  and not (source == cli or source.startswith(cli + "."))
                  and source.split(".")[1:2] != [next(iter(ENTRY_POINTS))])


# -- the package ------------------------------------------------------------------------------


GRAPH = import_graph(ROOT, PACKAGE)


def test_the_graph_sees_the_package():
    # Guard against a checker that finds nothing: the layers and some known edges are there.
    assert {f"{PACKAGE}.{layer}" for layer in LAYERS[1:]} <= set(GRAPH)
    assert f"{PACKAGE}.theory.maxwellian" in GRAPH[f"{PACKAGE}.theory.sonine"]
    assert f"{PACKAGE}.engines.dsmc" in GRAPH[f"{PACKAGE}.cli.dsmc"]  # an import inside a function
    assert f"{PACKAGE}.cli" in GRAPH[f"{PACKAGE}.__main__"]


def test_no_import_cycle():
    assert cycles(GRAPH) == []


def test_layers_import_downward_only():
    assert upward_imports(GRAPH, PACKAGE) == []


def test_nothing_imports_the_command_line():
    assert imports_of_cli(GRAPH, PACKAGE) == []


def test_the_theory_dispatcher_is_above_its_approximations():
    theory = f"{PACKAGE}.theory"
    assert {f"{theory}.maxwellian", f"{theory}.sonine"} <= GRAPH[theory]
    assert GRAPH[f"{theory}.sonine"] & {theory, f"{theory}.transient"} == set()
    assert not any(target.startswith(f"{PACKAGE}.cli") for target in GRAPH[f"{PACKAGE}.engines.dsmc"]
                   | GRAPH[f"{PACKAGE}.engines.md"])


@pytest.mark.parametrize("statement", ["import deltamix", "import deltamix.cli"])
def test_importing_the_package_or_the_command_line_is_light(statement):
    code = f"import sys; {statement}; print(sorted(m for m in ('scipy', 'matplotlib', 'pandas') if m in sys.modules))"
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert run.stdout.strip() == "[]"


def test_lazy_attributes_of_the_package():
    from deltamix import System, dsmc, md, theory  # noqa: F401

    assert dsmc.__name__ == "deltamix.engines.dsmc" and md.__name__ == "deltamix.engines.md"
    assert theory.__name__ == "deltamix.theory"
    with pytest.raises(AttributeError):
        deltamix.no_such_module  # noqa: B018


# -- the checker can fail -----------------------------------------------------------------------


def _write(root: Path, files: Dict[str, str]) -> None:
    for relative, text in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))


def test_the_checker_finds_cycles_upward_imports_and_imports_of_the_cli(tmp_path):
    root = tmp_path / "pkg"
    _write(root, {
        "__init__.py": "",
        "system.py": "",
        "theory/__init__.py": "from . import sonine\n",
        "theory/maxwellian.py": "from ..system import x\n",
        # a cycle through a function-level import, and an upward one
        "theory/sonine.py": "from . import maxwellian\ndef f():\n    from .. import theory\n    from ..engines import md\n",
        "engines/__init__.py": "",
        "engines/md.py": "import importlib\nimportlib.import_module('pkg.cli.common')\n",
        "cli/__init__.py": "from . import common\n",
        "cli/common.py": "from ..engines import md\n",
        "__main__.py": "from .cli import main\n",
    })
    graph = import_graph(root, "pkg")
    assert sorted(cycles(graph)) == [["pkg.cli.common", "pkg.engines.md"], ["pkg.theory", "pkg.theory.sonine"]]
    assert upward_imports(graph, "pkg") == ["pkg.engines.md (engines) imports pkg.cli.common (cli)",
                                            "pkg.theory.sonine (theory) imports pkg.engines.md (engines)"]
    assert imports_of_cli(graph, "pkg") == ["pkg.engines.md imports pkg.cli.common"]
