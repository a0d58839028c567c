"""The run folder is spelled in one module: no other module builds a path from a run-folder entry's name
(sgpg.contract.paths: RunPaths, SceneFiles, FlightFiles, ReconFiles). A name may still appear in a message
(`where` labels such as "plan.json: missing 'route'"); it may not be joined into a path, globbed or opened."""

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PATHS = ROOT / "sgpg" / "contract" / "paths.py"
PATH_CALLS = {"Path", "open", "glob", "rglob", "joinpath", "FileHandler", "with_name"}


def _entry_names() -> set[str]:
    names = set(re.findall(r'"([\w\-]+\.(?:json|csv|ply|log|db|md|png|rrd|npz))"', PATHS.read_text()))
    return names | {"images", "depth_debug", "sparse", "planning", "evaluation", "mission"}


def _path_uses(tree: ast.AST):
    """String constants (and f-string parts) that build a path: the right side of `/`, or an argument of a
    path-making call."""
    for node in ast.walk(tree):
        parts = []
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Div):
            parts = [node.right]
        elif isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in PATH_CALLS:
                parts = list(node.args)
        for p in parts:
            for c in ast.walk(p):
                if isinstance(c, ast.Constant) and isinstance(c.value, str):
                    yield c.lineno, c.value


def spelled(names: set[str]) -> list[str]:
    found = []
    for pkg in ("sgpg", "sim", "eval", "scenes"):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if path == PATHS:
                continue
            for line, text in _path_uses(ast.parse(path.read_text())):
                if any(text == n or text.endswith("/" + n) or text.startswith(n + "/") for n in names):
                    found.append(f"{path.relative_to(ROOT)}:{line} {text!r}")
    return found


def test_the_check_finds_a_spelled_name(tmp_path):
    tree = ast.parse('p = run / "metrics.json"\nq = open(f / "captures.json")\nr = Path("recon", "summary.json")')
    assert {t for _, t in _path_uses(tree)} == {"metrics.json", "captures.json", "recon", "summary.json"}


def test_no_module_but_the_paths_module_spells_a_run_folder_entry():
    names = _entry_names()
    assert {"plan.json", "metrics.json", "summary.json", "scene.json", "timings.json"} <= names
    assert not spelled(names), spelled(names)
