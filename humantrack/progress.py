"""Console reporting: progress bars on a terminal only, and logging to the console and a file.

A :class:`Progress` draws one bar per label on standard error when it is a terminal and stays
silent otherwise (pipes, CI, tests), so output that is captured holds only the log lines and the
results. :func:`run_logging` sends the ``humantrack`` logger's records to the console at the
chosen level and to a log file (at debug level) in the output folder.
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

__all__ = ["Progress", "run_logging", "LOGGER_NAME"]

LOGGER_NAME = "humantrack"


class Progress:
    """``progress(label, done, total)``: a one-line bar with rate and time left on a terminal.

    Parameters
    ----------
    stream : file, optional
        Where to draw (default ``sys.stderr``).
    enabled : bool, optional
        Force on or off (default: on exactly when ``stream`` is a terminal).
    unit : str
        What is counted ("frames").
    """

    def __init__(
        self, stream: TextIO | None = None, enabled: bool | None = None, unit: str = "frames"
    ) -> None:
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", lambda: False)
        self.enabled = bool(isatty()) if enabled is None else enabled
        self.unit = unit
        self._start: dict[str, tuple[float, int]] = {}

    def __call__(self, label: str, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        t0, d0 = self._start.setdefault(label, (now, done))
        width = 30
        filled = int(width * done / max(total, 1))
        bar = "#" * filled + "." * (width - filled)
        rate = (done - d0) / (now - t0) if now > t0 and done > d0 else 0.0
        left = f", {(total - done) / rate:.0f} s left" if rate > 0 and done < total else ""
        end = "\n" if done >= total else ""
        self.stream.write(
            f"\r{label:>12} [{bar}] {done}/{total} {self.unit} ({rate:.1f}/s{left})   {end}"
        )
        self.stream.flush()
        if done >= total:
            self._start.pop(label, None)


@contextmanager
def run_logging(
    log_file: str | Path | None, level: str = "info", console: bool = True
) -> Iterator[logging.Logger]:
    """Log ``humantrack`` records to standard error at ``level`` and, at debug level, to
    ``log_file`` (appended, so a resumed run keeps the first run's log); handlers are removed
    on exit."""
    logger = logging.getLogger(LOGGER_NAME)
    logger.setLevel(logging.DEBUG)
    handlers: list[logging.Handler] = []
    if console:
        con = logging.StreamHandler(sys.stderr)
        con.setLevel(getattr(logging, level.upper()))
        con.setFormatter(logging.Formatter("%(message)s"))
        handlers.append(con)
    if log_file is not None:
        Path(log_file).parent.mkdir(parents=True, exist_ok=True)
        fh = logging.FileHandler(log_file, encoding="utf-8")
        fh.setLevel(logging.DEBUG)
        fh.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
        handlers.append(fh)
    for h in handlers:
        logger.addHandler(h)
    try:
        yield logger
    finally:
        for h in handlers:
            logger.removeHandler(h)
            h.close()
