"""Shared by the reliability tests: a copy of the tiny studio sequence, the quickest track
settings and a finished two-frame run to damage."""

from __future__ import annotations

import shutil
from pathlib import Path

from track_helpers import small_sequence

from humantrack.cli import main

#: Two frames, one layer of 20 particles, no radii fit, no recording: seconds per run.
QUICK = [
    "--frames",
    "2",
    "--set",
    "tracker.apf.particles=20",
    "--set",
    "tracker.apf.layers=1",
    "--set",
    "tracker.fit_shape=false",
    "--no-record",
]


def copy_sequence(folder: Path) -> Path:
    """A private copy of the tiny studio sequence at ``folder``."""
    shutil.copytree(small_sequence(), folder)
    return folder


def track(seq: Path, out: Path, *extra: str) -> int:
    """``humantrack track SEQ --out OUT`` with :data:`QUICK` (then ``extra``)."""
    return main(["track", str(seq), "--out", str(out), *QUICK, *extra])


def error_lines(err: str) -> list[str]:
    """The ``error:`` lines of a command's standard error (a clear refusal has exactly one)."""
    assert "Traceback" not in err, err
    return [line for line in err.splitlines() if "error:" in line]


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` by relative path, with its bytes."""
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }
