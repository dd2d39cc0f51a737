"""The package writes nothing beside its own files: Numba's cache lives in the user cache."""

from __future__ import annotations

import importlib
import os
import pkgutil
import subprocess
import sys
from pathlib import Path

import numba
import pytest
from track_helpers import TINY, small_sequence

import humantrack
from humantrack import _jit
from humantrack.datasets import data_dir

PACKAGE = Path(humantrack.__file__).resolve().parent


def _kernels() -> list:
    """Every Numba dispatcher defined in the package's modules."""
    found = []
    for info in pkgutil.walk_packages(humantrack.__path__, "humantrack."):
        if info.name.startswith("humantrack.data") or info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for value in vars(module).values():
            if isinstance(value, numba.core.registry.CPUDispatcher):
                if value.py_func.__module__ == info.name:
                    found.append(value)
    return found


def test_every_kernel_caches_outside_the_package():
    kernels = _kernels()
    assert len(kernels) > 40
    cache_dir = _jit.numba_cache_dir().resolve()
    for dispatcher in kernels:
        cache = dispatcher._cache
        path = Path(cache._cache_path).resolve()
        assert cache_dir in path.parents, (dispatcher.py_func.__qualname__, path)
        assert PACKAGE not in path.parents


def test_cache_folder_order(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("HUMANTRACK_CACHE", str(tmp_path / "root"))
    assert _jit.find_cache_dir() == tmp_path / "root" / "numba"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert _jit.find_cache_dir() == tmp_path / "mine"
    # An unwritable preferred folder (a file stands where it should be) falls back to temp.
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    (tmp_path / "blocked").write_text("")
    monkeypatch.setenv("HUMANTRACK_CACHE", str(tmp_path / "blocked"))
    fallback = _jit.find_cache_dir()
    assert fallback.is_dir() and fallback.name.startswith("humantrack-numba-")


def test_kernel_decorator_keeps_numbas_own_setting(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    before = numba.config.CACHE_DIR

    @_jit.kernel(inline="never")
    def twice(x):
        return 2 * x

    assert twice(3) == 6 and twice.py_func(3) == 6
    assert numba.config.CACHE_DIR == before
    assert _jit.numba_cache_dir().resolve() in Path(twice._cache._cache_path).resolve().parents


def test_importing_sets_no_environment_variable():
    env = {k: v for k, v in os.environ.items() if k != "GOMP_SPINCOUNT"}
    code = "import os, humantrack.cli, humantrack.tracking; print(os.environ.get('GOMP_SPINCOUNT'))"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == "None"


def _listing(*roots: Path) -> set[str]:
    return {str(p) for root in roots for p in root.rglob("*")}


@pytest.fixture()
def user_env():
    """An environment whose default Numba cache is this process's (compiled kernels reused),
    reached through the default lookup rather than ``NUMBA_CACHE_DIR``."""
    env = dict(os.environ)
    cache = _jit.numba_cache_dir()
    if "NUMBA_CACHE_DIR" not in env and cache.name == "numba":
        env["HUMANTRACK_CACHE"] = str(cache.parent)
    return env


def test_a_short_job_writes_nothing_under_the_package(tmp_path, user_env):
    sequence = small_sequence()
    roots = (PACKAGE, data_dir())
    before = _listing(*roots)
    out = tmp_path / "run"
    args = ["track", str(sequence), "--out", str(out), "--frames", "2", "--no-record", *TINY]
    # -B: the interpreter's own bytecode cache is not the package's doing.
    result = subprocess.run(
        [sys.executable, "-B", "-m", "humantrack", *args],
        env=user_env,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert (out / "joints.csv").is_file()
    assert _listing(*roots) - before == set()
