"""Where independent cells of work run: in this process, or on a Dask cluster.

A *cell* is one pure piece of work, such as tracking one trial or one (clip, method, seed) of
the paper's experiment: a module-level function and its arguments in, a picklable value out,
with every file it writes under a folder of its own. Because a cell reads nothing but its
arguments and the files they name, it gives the same result wherever it runs.

Three executors share one interface, :meth:`Executor.run`:

* :class:`SerialExecutor` runs the cells one after the other in this process (the default).
* :class:`DaskExecutor` with ``workers=N`` starts a local Dask cluster of N single-threaded
  worker processes; with ``scheduler="tcp://HOST:8786"`` it uses an existing cluster.

Dask is optional (``pip install "humantrack[cluster]"``); :func:`make_executor` says how to
install it when it is missing. A cell that raises is reported as failed
(:attr:`CellOutcome.error`) and the others go on. Ctrl-C cancels the cells that have not
finished; the ones that have were already handed to ``on_done``.

References
----------
.. [1] M. Rocklin, "Dask: Parallel computation with blocked algorithms and task scheduling",
   Proceedings of the 14th Python in Science Conference, 2015.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from humantrack._jit import numba_cache_dir
from humantrack.errors import ConfigError, HumantrackError

__all__ = [
    "Cell",
    "CellOutcome",
    "Executor",
    "SerialExecutor",
    "DaskExecutor",
    "make_executor",
    "run_cell",
]

INSTALL_HINT = 'pip install "humantrack[cluster]"'


@dataclass(frozen=True)
class Cell:
    """One independent piece of work.

    Attributes
    ----------
    key : str
        A name unique among the cells of one run (a trial's name, ``"jog/method 3/seed 2"``).
    fn : callable
        A module-level function (workers import it by name).
    args : tuple
    kwargs : mapping
    """

    key: str
    fn: Callable[..., Any]
    args: tuple = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class CellOutcome:
    """What one cell gave.

    Attributes
    ----------
    key : str
    value : object
        The function's return value (None when it failed).
    error : str or None
        One line saying why the cell failed; None when it succeeded.
    seconds : float
        Wall time of the cell where it ran.
    host : str
        The machine that ran it.
    """

    key: str
    value: Any
    error: str | None
    seconds: float
    host: str

    @property
    def ok(self) -> bool:
        """True when the cell succeeded."""
        return self.error is None


def run_cell(
    key: str, fn: Callable[..., Any], args: tuple, kwargs: Mapping[str, Any]
) -> CellOutcome:
    """Run one cell and catch its failure (this is what every executor runs on a worker).

    A :class:`~humantrack.errors.HumantrackError` or :class:`OSError` becomes its one-line
    message; any other exception its type, message and the last line of its traceback, so
    that a bug is recognisable without stopping the other cells.
    """
    host = socket.gethostname()
    t0 = time.perf_counter()
    try:
        value = fn(*args, **dict(kwargs))
    except (HumantrackError, OSError) as exc:
        return CellOutcome(key, None, str(exc), time.perf_counter() - t0, host)
    except Exception as exc:  # noqa: BLE001 - reported, and the other cells go on
        where = traceback.extract_tb(exc.__traceback__)[-1]
        place = f" ({os.path.basename(where.filename)}:{where.lineno})"
        message = f"{type(exc).__name__}: {exc}{place}"
        return CellOutcome(key, None, message, time.perf_counter() - t0, host)
    return CellOutcome(key, value, None, time.perf_counter() - t0, host)


class Executor(Protocol):
    """Runs cells; ``on_done`` sees each outcome as soon as it is known."""

    name: str

    def run(
        self, cells: Iterable[Cell], on_done: Callable[[CellOutcome], None] | None = None
    ) -> list[CellOutcome]:
        """Run every cell; the outcomes come back in the order of ``cells``."""
        ...

    def close(self) -> None:
        """Release the executor's resources (a cluster's processes)."""
        ...


class SerialExecutor:
    """Every cell in this process, one after the other, in order."""

    name = "serial"

    def run(
        self, cells: Iterable[Cell], on_done: Callable[[CellOutcome], None] | None = None
    ) -> list[CellOutcome]:
        """Run the cells in order (see :class:`Executor`)."""
        outcomes = []
        for cell in cells:
            outcome = run_cell(cell.key, cell.fn, cell.args, cell.kwargs)
            outcomes.append(outcome)
            if on_done is not None:
                on_done(outcome)
        return outcomes

    def close(self) -> None:
        """Nothing to release."""


class DaskExecutor:
    """Cells as tasks of a Dask cluster: a local one of ``workers`` processes, or ``scheduler``.

    Each local worker is a process with one thread, so kernels that use threads get the
    worker's own core; ``threads`` sets ``NUMBA_NUM_THREADS`` and ``OMP_NUM_THREADS`` for the
    local workers (default 1). Local workers share this process's Numba cache folder.
    """

    def __init__(
        self, workers: int | None = None, scheduler: str | None = None, threads: int = 1
    ) -> None:
        if (workers is None) == (scheduler is None):
            raise ConfigError("give either a number of local workers or a scheduler address")
        if workers is not None and workers < 1:
            raise ConfigError(f"a local cluster needs at least 1 worker, got {workers}")
        distributed = _import_distributed()
        self._cluster = None
        if scheduler is not None:
            self.name = f"dask scheduler {scheduler}"
            try:
                self._client = distributed.Client(scheduler, timeout="20s")
            except OSError as exc:
                raise ConfigError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from exc
        else:
            self.name = f"local dask cluster of {workers} workers"
            env = {
                "NUMBA_NUM_THREADS": str(threads),
                "OMP_NUM_THREADS": str(threads),
                # the workers load the kernels this process compiled, instead of compiling again
                "NUMBA_CACHE_DIR": str(numba_cache_dir()),
            }
            self._cluster = distributed.LocalCluster(
                n_workers=workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
                env=env,
            )
            self._client = distributed.Client(self._cluster)
        self._as_completed = distributed.as_completed

    def run(
        self, cells: Iterable[Cell], on_done: Callable[[CellOutcome], None] | None = None
    ) -> list[CellOutcome]:
        """Submit every cell, hand each outcome to ``on_done`` as it finishes (any order);
        return them in the order of ``cells``. Ctrl-C cancels the unfinished cells."""
        cells = list(cells)
        futures = {
            self._client.submit(
                run_cell, c.key, c.fn, c.args, dict(c.kwargs), key=f"cell-{i}-{c.key}", pure=False
            ): i
            for i, c in enumerate(cells)
        }
        outcomes: list[CellOutcome | None] = [None] * len(cells)
        try:
            for future in self._as_completed(list(futures)):
                i = futures[future]
                try:
                    outcome = future.result()
                except Exception as exc:  # noqa: BLE001 - a worker lost, a cell not picklable
                    outcome = CellOutcome(
                        cells[i].key, None, f"{type(exc).__name__}: {exc}", 0.0, ""
                    )
                outcomes[i] = outcome
                if on_done is not None:
                    on_done(outcome)
        except KeyboardInterrupt:
            self._client.cancel([f for f, i in futures.items() if outcomes[i] is None])
            raise
        return [o for o in outcomes if o is not None]

    def close(self) -> None:
        """Close the client and, for a local cluster, stop its workers."""
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError as exc:
        raise ConfigError(
            f"running on a Dask cluster needs Dask's distributed scheduler: {INSTALL_HINT}"
        ) from exc
    return distributed


def make_executor(workers: int = 0, scheduler: str | None = None) -> Executor:
    """The executor a command line asks for: serial (``workers=0`` and no scheduler), a local
    Dask cluster of ``workers`` processes, or the Dask cluster at ``scheduler``.

    Raises
    ------
    ConfigError
        Both given, a negative count, Dask missing (with the command that installs it), or a
        scheduler that cannot be reached.
    """
    if workers < 0:
        raise ConfigError(f"--workers must be 0 (serial) or more, got {workers}")
    if scheduler is not None and workers:
        raise ConfigError("give --workers (a local cluster) or --scheduler, not both")
    if scheduler is not None:
        return DaskExecutor(scheduler=scheduler)
    if workers:
        return DaskExecutor(workers=workers)
    return SerialExecutor()
