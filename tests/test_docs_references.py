"""Docstrings and comments point only to files a clone of the repository has.

Papers are cited by authors and title; a convention is stated where it applies. Notes kept
outside the repository (a paper transcript, a conventions or design note, a shared folder) are
not something a reader of the code can open, so no source file may point to them.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
#: Folders whose text files are scanned (README.md is left to its own review).
SCANNED = ("humantrack", "pipelines", "tests", "docs")
SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".yaml", ".yml"}
#: References to files that are not part of the repository.
#: (The folder names are joined here so that this file does not itself contain them.)
_OUTSIDE = ("/".join(("..", "shared")), "/".join(("", "work", "shared")))
FORBIDDEN = ("paper.md", "CONVENTIONS.md", "REFERENCE.md", "DESIGN.md", *_OUTSIDE)
#: A path into the repository's own docs folder, e.g. ``docs/sequence-format.md``.
DOCS_PATH = re.compile(r"\bdocs/[\w.-]+\.md\b")


def _text_files(root: Path, folders: tuple[str, ...]) -> list[Path]:
    """Text files under ``root/<folder>`` for every folder, this test file excluded."""
    this = Path(__file__).resolve()
    files = []
    for folder in folders:
        for path in sorted((root / folder).rglob("*")):
            if path.is_file() and path.suffix in SUFFIXES and path.resolve() != this:
                files.append(path)
    return files


def _forbidden_references(root: Path, folders: tuple[str, ...]) -> list[str]:
    """``"<file>:<line>: <reference>"`` for every forbidden reference found."""
    found = []
    for path in _text_files(root, folders):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for ref in FORBIDDEN:
                if ref in line:
                    found.append(f"{path.relative_to(root)}:{number}: {ref}")
    return found


def _missing_docs(root: Path, folders: tuple[str, ...]) -> list[str]:
    """``"<file>:<line>: docs/<name>.md"`` for every docs path that ``root`` does not have."""
    missing = []
    for path in _text_files(root, folders):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for ref in DOCS_PATH.findall(line):
                if not (root / ref).is_file():
                    missing.append(f"{path.relative_to(root)}:{number}: {ref}")
    return missing


def test_no_reference_to_files_outside_the_repository() -> None:
    found = _forbidden_references(REPO, SCANNED)
    assert not found, "references to files a clone does not have:\n" + "\n".join(found)


def test_every_docs_path_exists() -> None:
    missing = _missing_docs(REPO, SCANNED)
    assert not missing, "docs paths that do not exist:\n" + "\n".join(missing)


def test_the_scan_sees_the_repository() -> None:
    """The scan reads the package's sources, and the docs paths it checks are there."""
    files = {p.relative_to(REPO).as_posix() for p in _text_files(REPO, SCANNED)}
    assert "humantrack/__init__.py" in files and "tests/conftest.py" in files
    assert "tests/test_docs_references.py" not in files
    text = (REPO / "humantrack" / "io" / "sequence.py").read_text(encoding="utf-8")
    assert DOCS_PATH.search(text).group(0) == "docs/sequence-format.md"


@pytest.mark.parametrize("reference", FORBIDDEN)
def test_a_planted_reference_is_found(tmp_path: Path, reference: str) -> None:
    module = tmp_path / "pkg" / "module.py"
    module.parent.mkdir()
    module.write_text(f'"""Module.\n\nSee {reference} for the details.\n"""\n', encoding="utf-8")
    (tmp_path / "pkg" / "clean.py").write_text('"""Nothing to see."""\n', encoding="utf-8")
    assert _forbidden_references(tmp_path, ("pkg",)) == [f"pkg/module.py:3: {reference}"]


def test_a_missing_docs_path_is_found(tmp_path: Path) -> None:
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "there.md").write_text("# There\n", encoding="utf-8")
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "a.py").write_text(
        "# see docs/there.md and docs/gone.md\n", encoding="utf-8"
    )
    assert _missing_docs(tmp_path, ("pkg",)) == ["pkg/a.py:1: docs/gone.md"]
