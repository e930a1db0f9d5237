"""The package's import graph has no cycle, counting imports inside functions too (issue 20).

A cycle (``planning -> registry -> optimal -> planning`` was one) works only because some import
is deferred, and it makes the layering unreadable: which module is below which. Every
``import ompl_slip...`` and ``from ompl_slip... import ...`` anywhere in a module is an edge (a
``from package import module`` goes to that module); a package's own ``__init__`` importing its
submodules is not a cycle unless a submodule imports the package back.
"""

from __future__ import annotations

import ast
from pathlib import Path

import ompl_slip

ROOT = Path(ompl_slip.__file__).resolve().parent


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    modules = {module_name(p): p for p in ROOT.rglob("*.py")}
    # compiled extensions (step_check._fast) are leaves: importing one imports nothing of ours
    leaves = {".".join(p.relative_to(ROOT.parent).parts[:-1] + (p.name.split(".")[0],)) for p in ROOT.rglob("*.so")}
    leaves.add("ompl_slip.safety.step_check._fast")    # also where it was not built
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        edges = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                edges |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("ompl_slip"):
                named = {f"{node.module}.{a.name}" for a in node.names}
                subs = named & (modules.keys() | leaves)
                edges |= (subs - leaves) if subs else ({node.module} & modules.keys())
        graph[name] = edges - {name}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        stack.append(n)
        for d in sorted(graph.get(n, ())):
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if d not in state:
                found = visit(d)
                if found:
                    return found
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def test_the_import_graph_has_no_cycle():
    graph = import_graph()
    assert len(graph) > 60 and "ompl_slip.ompl.planning.setup" in graph["ompl_slip.ompl.planning.solve"]
    cycle = find_cycle(graph)
    assert cycle is None, " -> ".join(cycle)


def test_the_check_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_every_ompl_module_is_in_a_room():
    # ompl_slip/ompl/ holds only its rooms, each named for its concern (issue 20): a newcomer
    # reads the file list as a table of contents
    ompl = ROOT / "ompl"
    assert sorted(p.name for p in ompl.glob("*.py")) == ["__init__.py"]
    rooms = {p.name for p in ompl.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert rooms == {"benchmark", "checker", "planners", "planning"}
    assert (ompl / "checker" / "validity.py").exists() and not (ompl / "glue.py").exists()


def test_the_former_module_names_still_import():
    # what users imported from the flat layout: the rooms' packages hand it on, lazily
    from ompl_slip.ompl.benchmark import run_benchmark
    from ompl_slip.ompl.benchmark.run import run_benchmark as run
    from ompl_slip.ompl.planning import build_setup, plan
    from ompl_slip.ompl.planning.setup import build_setup as setup
    from ompl_slip.ompl.planning.solve import plan as solve

    assert plan is solve and build_setup is setup and run_benchmark is run
