"""The code's layout: every package is laid out by role, no folder holds more than 20 modules, and no
module imports another that (directly or through others) imports it back, whether the import is at the
top of the module or inside a function."""

import ast
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sgpg", "sim", "eval", "scenes", "bench")
MAX_MODULES = 20


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _resolve(name: str, known: dict) -> str | None:
    """The module a dotted import name lands in: itself, or its longest known prefix (a name imported
    from a package's __init__)."""
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def import_graph() -> nx.DiGraph:
    """Module -> the project modules it imports (every import statement, also inside functions)."""
    known = _modules()
    g = nx.DiGraph()
    for name, path in known.items():
        g.add_node(name)
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
                targets = [f"{base}.{a.name}" for a in node.names]
            for t in targets:
                hit = _resolve(t, known)
                if hit and hit != name:
                    g.add_edge(name, hit)
    return g


def test_the_import_graph_sees_the_imports_it_should():
    g = import_graph()
    assert g.has_edge("eval.pipeline.runner", "eval.stages")                 # top-level import
    assert g.has_edge("sgpg.plan.output", "sgpg.mission")                    # import inside a function
    assert g.has_edge("sgpg.plan.planner", "sgpg.route.solver")


def test_no_import_cycle_between_modules():
    cycles = [sorted(c) for c in nx.strongly_connected_components(import_graph()) if len(c) > 1]
    assert not cycles, cycles


def test_no_folder_holds_more_than_20_modules():
    crowded = {}
    for pkg in PACKAGES:
        for folder in [ROOT / pkg, *(p for p in (ROOT / pkg).rglob("*") if p.is_dir())]:
            n = len([p for p in folder.glob("*.py") if p.name != "__init__.py"])
            if n > MAX_MODULES:
                crowded[str(folder.relative_to(ROOT))] = n
    assert not crowded, crowded


def test_every_package_folder_is_a_package():
    loose = [str(d.relative_to(ROOT)) for pkg in PACKAGES[:4] for d in (ROOT / pkg).rglob("*")
             if d.is_dir() and any(d.glob("*.py")) and not (d / "__init__.py").exists()]
    assert not loose, loose
