"""Checkpoints of a tracking run: where it stopped, the filter's state, the tables' sizes.

A checkpoint is one ``.npz`` file written atomically (temporary file, then rename), so a crash
leaves the previous checkpoint or the new one. It holds the arrays of
:meth:`humantrack.tracking.tracker.BodyTracker.state_dict`, the generator state, the index of the
next frame to track, the byte size of every per-frame table when the checkpoint was taken (see
:mod:`humantrack.pipeline.tables`) and a fingerprint of the run's settings, so that ``--resume``
with other settings is refused rather than mixing two runs.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from humantrack.errors import InputError
from humantrack.fileio import atomic_write_bytes

__all__ = ["Checkpoint", "save_checkpoint", "load_checkpoint", "fingerprint"]

_ARRAYS = ("particles", "log_weights", "theta", "velocity", "last_estimate", "radii")


@dataclass(frozen=True)
class Checkpoint:
    """A run's state after ``next_frame`` frames.

    Attributes
    ----------
    next_frame : int
        Index of the first frame still to track.
    table_sizes : dict of str to int
        Bytes of every per-frame table holding exactly the frames before ``next_frame``.
    tracker : dict
        :meth:`BodyTracker.state_dict` (arrays and the ``rng`` state).
    fingerprint : str
        :func:`fingerprint` of the settings of the run.
    """

    next_frame: int
    table_sizes: dict[str, int]
    tracker: dict[str, Any]
    fingerprint: str


def fingerprint(*parts: str) -> str:
    """A short hash of text describing a run's settings."""
    digest = hashlib.sha256("\n\0".join(parts).encode("utf-8")).hexdigest()
    return digest[:16]


def save_checkpoint(path: str | Path, checkpoint: Checkpoint) -> None:
    """Write ``checkpoint`` to ``path`` atomically."""
    arrays = {k: checkpoint.tracker[k] for k in _ARRAYS if checkpoint.tracker.get(k) is not None}
    meta = {
        "next_frame": int(checkpoint.next_frame),
        "table_sizes": {k: int(v) for k, v in checkpoint.table_sizes.items()},
        "rng": checkpoint.tracker["rng"],
        "doubtful_run": int(checkpoint.tracker.get("doubtful_run", 0)),
        "fingerprint": checkpoint.fingerprint,
    }
    buffer = io.BytesIO()
    np.savez(buffer, meta=np.array(json.dumps(meta)), **arrays)
    atomic_write_bytes(path, buffer.getvalue())


def _field(meta: dict[str, Any], key: str, kind: type, path: Path) -> Any:
    if key not in meta:
        raise InputError(f"not a checkpoint of this version: no {key!r}", path=path, field=key)
    value = meta[key]
    if kind is int and (isinstance(value, bool) or not isinstance(value, int)):
        raise InputError(f"expected an integer, found {value!r}", path=path, field=key)
    if not isinstance(value, kind):
        raise InputError(f"expected {kind.__name__}, found {value!r}", path=path, field=key)
    return value


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`, checking every field.

    Raises
    ------
    InputError
        The file is missing, is not a readable ``.npz`` (a truncated zip), lacks a key, or holds
        a value of the wrong type or range (``next_frame`` < 1, a negative table size, an array
        that is not a finite float array); one message naming the file and the field. Whether the
        tables match (:meth:`humantrack.pipeline.tables.RunTables.check_sizes`) is the caller's
        check, before any file is touched.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(
            "nothing to resume: no checkpoint here (run without --resume first)", path=path
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            tracker: dict[str, Any] = {k: (data[k] if k in data else None) for k in _ARRAYS}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        reason = str(exc) or type(exc).__name__
        raise InputError(f"not a readable checkpoint ({reason})", path=path) from None
    if not isinstance(meta, dict):
        raise InputError("not a checkpoint: its meta entry is not a table", path=path)
    next_frame = _field(meta, "next_frame", int, path)
    if next_frame < 1:
        raise InputError(f"expected >= 1, found {next_frame}", path=path, field="next_frame")
    sizes = _field(meta, "table_sizes", dict, path)
    for name, size in sizes.items():
        if isinstance(size, bool) or not isinstance(size, int) or size < 0:
            raise InputError(
                f"expected a byte count >= 0, found {size!r}",
                path=path,
                field=f"table_sizes.{name}",
            )
    rng = _field(meta, "rng", dict, path)
    fp = _field(meta, "fingerprint", str, path)
    # Negative while a restart that was not kept holds the next one off
    # (BodyTracker.hold_off counts up from -restart_backoff).
    doubtful = meta.get("doubtful_run", 0)
    if isinstance(doubtful, bool) or not isinstance(doubtful, int):
        raise InputError(
            f"expected an integer, found {doubtful!r}", path=path, field="doubtful_run"
        )
    for key in ("particles", "theta"):
        if tracker[key] is None:
            raise InputError("the array is missing", path=path, field=key)
    for key, value in tracker.items():
        if value is not None and (value.dtype.kind != "f" or not np.all(np.isfinite(value))):
            if key == "log_weights" and value.dtype.kind == "f":
                continue  # log weights may be -inf
            raise InputError(
                f"expected finite floats, found {value.dtype} {value.shape}", path=path, field=key
            )
    tracker["rng"] = rng
    tracker["doubtful_run"] = doubtful
    return Checkpoint(
        next_frame=next_frame, table_sizes=dict(sizes), tracker=tracker, fingerprint=fp
    )
