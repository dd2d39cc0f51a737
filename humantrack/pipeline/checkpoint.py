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


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`."""
    path = Path(path)
    if not path.is_file():
        raise InputError(
            "nothing to resume: no checkpoint here (run without --resume first)", path=path
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            tracker: dict[str, Any] = {k: (data[k] if k in data else None) for k in _ARRAYS}
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"not a readable checkpoint: {exc}", path=path) from None
    tracker["rng"] = meta["rng"]
    tracker["doubtful_run"] = int(meta.get("doubtful_run", 0))
    return Checkpoint(
        next_frame=int(meta["next_frame"]),
        table_sizes={k: int(v) for k, v in meta["table_sizes"].items()},
        tracker=tracker,
        fingerprint=str(meta["fingerprint"]),
    )
