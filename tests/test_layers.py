"""The import graph follows the layers: nothing imports a module above it or beside it."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "humantrack"

#: Rank of each top-level module or package: imports go to a lower rank only (or stay inside
#: one package). The command line above the jobs, the jobs above the recording and the pipeline,
#: the pipeline above the algorithms, the algorithms above the foundation.
RANK = {
    "humantrack": 0,
    "humantrack.errors": 0,
    "humantrack.fileio": 0,
    "humantrack.metrics": 0,
    "humantrack.progress": 0,
    "humantrack.datasets": 1,
    "humantrack.checks": 1,
    "humantrack.settings": 1,
    "humantrack._jit": 2,
    "humantrack.body": 3,
    "humantrack.camera": 3,
    "humantrack.io": 4,
    "humantrack.render": 5,
    "humantrack.likelihood": 6,
    "humantrack.tracking": 7,
    "humantrack.silhouette": 7,
    "humantrack.config": 8,
    "humantrack.pipeline": 8,
    "humantrack.record": 9,
    "humantrack.jobs": 10,
    "humantrack.cli": 11,
    "humantrack.__main__": 12,
}


def _unit(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2])


def _imports() -> list[tuple[str, str, int]]:
    found = []
    for path in ROOT.rglob("*.py"):
        module = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)
        module = module.removesuffix(".__init__")
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                if name.split(".")[0] == "humantrack":
                    found.append((module, name, node.lineno))
    return found


def test_every_module_has_a_rank():
    units = {_unit(m) for m, _, _ in _imports()}
    assert units - set(RANK) == set()


def test_imports_only_go_down():
    wrong = []
    for module, target, line in _imports():
        a, b = _unit(module), _unit(target)
        if a == b:
            continue
        if RANK[b] >= RANK[a]:
            wrong.append(f"{module}:{line} imports {target}")
    assert wrong == []
