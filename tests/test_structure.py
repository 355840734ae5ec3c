"""The packages' structure (issue 17 item 4): no import cycles among the
project's modules, and importing the libraries costs no pracmln, pybullet or
Tk until they are needed."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("pracmln_fastexact", "memory_builder", "queries", "sim_eval", "robot_memory_cli")


def _module(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _nodes(tree: ast.AST):
    """Every node, but not the bodies of ``if TYPE_CHECKING:`` (imports for annotations only)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            continue
        yield node
        yield from _nodes(node)


def _imports(path: Path, module: str) -> set[str]:
    """Modules ``module`` imports, at its top or inside a function (a lazy import
    still ties the two modules together), but not for annotations only."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in _nodes(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.add(base)
            found |= {f"{base}.{alias.name}" for alias in node.names}
    return found


def test_no_import_cycles():
    graph = nx.DiGraph()
    paths = {_module(p): p for package in PACKAGES for p in (ROOT / package).rglob("*.py")}
    for module, path in paths.items():
        graph.add_node(module)
        for target in _imports(path, module):
            if target in paths and target != module:
                graph.add_edge(module, target)
    # a package's __init__ importing its own modules is how packages work; a module importing
    # its package's __init__ is not a cycle in that sense either, so leave package nodes out
    modules = graph.subgraph(m for m in graph if not (ROOT / m.replace(".", "/") / "__init__.py").exists())
    assert list(nx.simple_cycles(modules)) == []


def test_the_libraries_import_without_pracmln_pybullet_or_tk():
    code = (
        "import sys\nimport memory_builder, queries, sim_eval, robot_memory_cli.main\n"
        "robot_memory_cli.main.build_parser()\n"
        "print(sorted(m for m in ('pracmln', 'pybullet', 'tkinter') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"
