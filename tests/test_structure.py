"""The packages' structure: no import cycles among the
project's modules, and importing the libraries costs no pracmln, pybullet or
Tk until they are needed."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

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


def test_help_imports_no_library_a_command_needs():
    """``robot-memory --help`` builds the parser of every subcommand without the
    libraries the commands run on (so that it starts at once)."""
    code = (
        "import sys\nfrom robot_memory_cli.main import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print(sorted(m for m in ('numpy', 'scipy', 'rdflib', 'networkx', 'pracmln', 'pybullet', 'tkinter', 'dask') "
        "if m in sys.modules), file=sys.stderr)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert "learn" in out.stdout and out.stderr.strip() == "[]"


#: The subcommands a plan or a learning job runs, and what they must not import.
HEAVY = ("tkinter", "pybullet", "matplotlib", "fastapi", "pracmln.mlnquery", "pracmln.mlnlearn")


@pytest.mark.slow
def test_the_query_and_learning_commands_import_only_what_they_use(tmp_path):
    from memory_builder import learn
    from memory_builder.log_writer import Goal, write_goals
    from queries.notation import parse_designator

    goal = Goal([["OBJECT-IN-HAND", "?OBJ"]], {"?OBJ": parse_designator("(an object (type mug))")}, None)
    write_goals(tmp_path / "episode", [goal], 0)
    learn([tmp_path / "episode"], tmp_path / "memory")
    memory, episode = str(tmp_path / "memory"), str(tmp_path / "episode")
    commands = {
        "learn": ["learn", episode, "--memory", str(tmp_path / "other")],
        "info": ["info", "--memory", memory],
        "success": ["success", "--memory", memory, "--task", "ACHIEVE", "--goal", "OBJECT-IN-HAND ?OBJ"],
        "expect": ["expect", "--memory", memory, "--location", "(a location (on counter))"],
        "complete": ["complete", "--memory", memory, "--parameter", "?OBJ=(an object (type mug))"],
        "query": ["query", "--memory", memory, "--task", "ACHIEVE", "--goal", "OBJECT-IN-HAND ?OBJ"]
        + ["--parameter", "?OBJ=(an object (type mug))", "--query", "failure(Task,?f)"],
    }
    code = (
        "import sys, json\nfrom robot_memory_cli.main import main\n"
        "rc = main(json.loads(sys.argv[1]))\n"
        f"print(json.dumps([rc, [m for m in {HEAVY!r} if m in sys.modules]]), file=sys.stderr)"
    )
    for name, argv in commands.items():
        done = subprocess.run(
            [sys.executable, "-c", code, json.dumps(argv)], capture_output=True, text=True, cwd=ROOT, timeout=300
        )
        rc, loaded = json.loads(done.stderr.strip().splitlines()[-1])
        assert (name, rc, loaded) == (name, 0, []), done.stderr
