"""The import graph follows the layers: nothing imports a module above it or beside it."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1] / "humantrack"

#: Rank of each top-level module or package: imports go to a lower rank only (or stay inside
#: one package). The command line above the jobs, the jobs above the recording and the pipeline,
#: the pipeline above the algorithms, the algorithms above the foundation. ``cones`` (the
#: projection and row-extent kernels the rasteriser and the likelihoods share) sits above the
#: body and the cameras, below both of its users.
RANK = {
    "humantrack": 0,
    "humantrack.errors": 0,
    "humantrack.fileio": 0,
    "humantrack.metrics": 0,
    "humantrack.progress": 0,
    "humantrack.datasets": 1,
    "humantrack._jit": 2,
    "humantrack.body": 3,
    "humantrack.camera": 3,
    "humantrack.io": 4,
    "humantrack.cones": 4,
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


def _modules() -> list[tuple[str, ast.Module]]:
    """(dotted name, parsed source) of every module of the package."""
    found = []
    for path in ROOT.rglob("*.py"):
        module = ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)
        found.append((module.removesuffix(".__init__"), ast.parse(path.read_text())))
    return found


def _imports() -> list[tuple[str, str, int]]:
    found = []
    for module, tree in _modules():
        for node in ast.walk(tree):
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


def _private(name: str) -> bool:
    """An underscore name that is not a dunder (``__version__`` and ``__init__`` are public)."""
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _imported_names() -> list[tuple[str, str, int]]:
    """(importing module, ``package.module.name``, line) of every name taken from the package
    by ``from humantrack... import name``."""
    found = []
    for module, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module:
                if node.module.split(".")[0] == "humantrack":
                    found.extend(
                        (module, f"{node.module}.{a.name}", node.lineno) for a in node.names
                    )
    return found


def test_no_private_module_imported_across_packages():
    wrong = []
    for module, target, line in _imports():
        private = any(part.startswith("_") and part != "__init__" for part in target.split("."))
        if private and target != "humantrack._jit" and _unit(module) != _unit(target):
            wrong.append(f"{module}:{line} imports {target}")
    assert wrong == []


def test_no_private_name_imported_across_packages():
    wrong = []
    for module, target, line in _imported_names():
        private = _private(target.rsplit(".", 1)[1])
        if private and target != "humantrack._jit" and _unit(module) != _unit(target):
            wrong.append(f"{module}:{line} imports {target}")
    assert wrong == []
