"""Compiling humantrack's Numba kernels, with their on-disk cache kept outside the package.

Every kernel is declared with :func:`kernel` instead of ``numba.njit(cache=True, ...)``. The
compiled machine code is cached, so a second run does not compile again, but never beside the
package's own files: an installed package may sit in a read-only ``site-packages``, and files
left there outlive an uninstall (a later editable install would then find a stray
``humantrack/`` folder and import it as a namespace package).

Where the cache lives, first match wins:

1. ``$NUMBA_CACHE_DIR``, when the user set it (Numba's own setting, left alone);
2. ``$HUMANTRACK_CACHE/numba``;
3. ``$XDG_CACHE_HOME/humantrack/numba``, else ``~/.cache/humantrack/numba``;
4. when that folder cannot be created or written, ``<temp dir>/humantrack-numba-<user>``.

The folder may be deleted at any time; the kernels are then compiled again on their next use
(about a minute for the whole package on 2 cores).

:func:`tune_openmp` sets the OpenMP spin time of Numba's worker threads; the command line and
the benchmark scripts call it where their work starts, never at import.
"""

from __future__ import annotations

import functools
import getpass
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba

__all__ = ["kernel", "numba_cache_dir", "find_cache_dir", "tune_openmp", "OPENMP_SPINCOUNT"]

#: GNU OpenMP's ``GOMP_SPINCOUNT`` for Numba's worker threads: idle threads spin this many
#: iterations (well under a millisecond) before they sleep. The tracker calls its threaded
#: likelihood once per annealing layer, about a millisecond apart; threads that slept at once
#: (``OMP_WAIT_POLICY=PASSIVE``) ran it at 34-39 frames/s at 1/2 where this spin gave 48-49,
#: the same as spinning without end (``pipelines/benchmark.py --only tracker``, 2 runs each).
OPENMP_SPINCOUNT = "300000"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


@functools.cache
def numba_cache_dir() -> Path:
    """The folder that holds the compiled kernels (see the module notes for the order).

    Returns
    -------
    Path
        An existing, writable folder outside the package, found at the first call and kept for
        the rest of the process (so every kernel shares one folder).
    """
    return find_cache_dir()


def find_cache_dir() -> Path:
    """:func:`numba_cache_dir` as the environment says it now (not remembered)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"])
    # Imported here: the data-folder helpers must not import this module's Numba side.
    from humantrack.datasets import default_cache_dir

    preferred = default_cache_dir() / "numba"
    if _writable(preferred):
        return preferred
    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    fallback = Path(tempfile.gettempdir()) / f"humantrack-numba-{user}"
    fallback.mkdir(parents=True, exist_ok=True)
    return fallback


def _cached(decorate: Callable[[Callable], Any], function: Callable) -> Any:
    """Apply a ``numba.njit(cache=True, ...)`` decorator with the cache folder set to
    :func:`numba_cache_dir`. Numba fixes a function's cache folder when the decorator is applied
    (its cache locator reads ``numba.config.CACHE_DIR`` then), so the setting is changed for
    that moment only and Numba's configuration is left as the user had it."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return decorate(function)
    before = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(numba_cache_dir())
    try:
        return decorate(function)
    finally:
        numba.config.CACHE_DIR = before


def kernel(function: Callable | None = None, /, **options: Any) -> Any:
    """``numba.njit`` with ``cache=True`` and the cache kept outside the package.

    Use as ``@kernel`` or ``@kernel(parallel=True, inline="always", ...)``; every option is
    passed to :func:`numba.njit`. The returned dispatcher is Numba's own, ``py_func`` included.

    Parameters
    ----------
    function : callable, optional
        The function, when used without arguments.
    **options
        Options of :func:`numba.njit` (``cache`` is always on).
    """
    options["cache"] = True
    decorate = numba.njit(**options)
    if function is not None:
        return _cached(decorate, function)
    return functools.partial(_cached, decorate)


def tune_openmp() -> None:
    """Let idle OpenMP worker threads spin briefly before sleeping (:data:`OPENMP_SPINCOUNT`).

    Takes effect only when called before Numba starts its thread pool, so call it where a job
    starts. A ``GOMP_SPINCOUNT`` the user set is kept.
    """
    os.environ.setdefault("GOMP_SPINCOUNT", OPENMP_SPINCOUNT)
