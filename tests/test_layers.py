"""The import graph follows the layers: nothing imports a module above it or beside it."""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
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
    "humantrack.lazy": 0,
    "humantrack.fileio": 0,
    "humantrack.metrics": 1,
    "humantrack.progress": 0,
    "humantrack.datasets": 1,
    "humantrack.checks": 1,
    "humantrack.settings": 1,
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


#: Packages whose ``__init__`` documents its modules and re-exports nothing: each module there is
#: an entry point of its own (one job per command, one piece of the dataflow).
NAMESPACES = {"humantrack", "humantrack.jobs", "humantrack.pipeline"}


def _bound(tree: ast.Module) -> set[str]:
    """Names a module binds at its top level (imports, also under ``if TYPE_CHECKING:``,
    assignments, functions, classes): what type checkers and editors see."""
    names = set()
    for node in tree.body:
        body = node.body if isinstance(node, ast.If) else [node]
        for item in body:
            if isinstance(item, ast.Import | ast.ImportFrom):
                names.update((a.asname or a.name).split(".")[0] for a in item.names)
            elif isinstance(item, ast.FunctionDef | ast.ClassDef):
                names.add(item.name)
            elif isinstance(item, ast.Assign | ast.AnnAssign):
                targets = item.targets if isinstance(item, ast.Assign) else [item.target]
                names.update(t.id for t in targets if isinstance(t, ast.Name))
    return names


def _packages() -> list[tuple[str, Path]]:
    return [
        (".".join(p.parent.relative_to(ROOT.parent).parts), p)
        for p in sorted(ROOT.rglob("__init__.py"))
    ]


def test_every_package_shows_its_public_names():
    """Every package has a docstring and (but for the namespaces) an ``__all__`` whose names its
    ``__init__`` imports (for the lazy ones, under ``TYPE_CHECKING``) and gives at run time, none
    of them the name of one of its modules: a function re-exported under its module's name
    (``cleanup`` of ``silhouette/cleanup.py``) would hide the module."""
    wrong = []
    for package, path in _packages():
        tree = ast.parse(path.read_text())
        if ast.get_docstring(tree) is None:
            wrong.append(f"{package}: no docstring")
        if package in NAMESPACES:
            continue
        module = importlib.import_module(package)
        exported = getattr(module, "__all__", None)
        if exported is None:
            wrong.append(f"{package}: no __all__")
            continue
        modules = {p.stem for p in path.parent.glob("*.py")}
        modules |= {p.parent.name for p in path.parent.glob("*/__init__.py")}
        bound = _bound(tree)
        lazy = getattr(module, "_EXPORTS", None)
        if lazy is not None and sorted(n for names in lazy.values() for n in names) != sorted(
            exported
        ):
            wrong.append(f"{package}: _EXPORTS and __all__ differ")
        for name in exported:
            if name in modules:
                wrong.append(f"{package}: {name} hides the module of that name")
            if name not in bound:
                wrong.append(f"{package}: {name} of __all__ is not imported there")
            if not hasattr(module, name):
                wrong.append(f"{package}: {name} of __all__ is missing at run time")
    assert wrong == []


def test_one_module_of_a_lazy_package_imports_no_other():
    """What :mod:`humantrack.config` takes from io and silhouette (so what the command line's help
    waits for) loads those modules only, not the packages' other modules (pandas, OpenCV)."""
    code = (
        "import sys, humantrack.io.toml_write, humantrack.silhouette.config\n"
        "print(sorted(m for m in sys.modules if m.startswith(('humantrack.io', 'humantrack.sil'))))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    expected = ["humantrack.io", "humantrack.io.toml_write", "humantrack.silhouette"]
    assert out.stdout.strip() == str([*expected, "humantrack.silhouette.config"])
