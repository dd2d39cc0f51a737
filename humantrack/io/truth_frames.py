"""Ground-truth tables matched to the video by their ``frame`` column, checked once.

``groundtruth/joints.csv`` and ``groundtruth/states.csv`` hold one row per frame, with the frame
number in a ``frame`` column (docs/sequence-format.md). Their rows are looked up by that number,
never by position, so the run's errors and ``humantrack evaluate``'s agree whatever the row order.
A table is refused, with one message naming the file and the frame, when it has no rows, holds a
frame twice, holds a negative frame number, or lacks a frame that is to be tracked. Rows after the
video's last frame are allowed and unused (a studio clip rendered shorter keeps its whole
ground truth).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humantrack.errors import SequenceError

__all__ = ["frame_rows", "check_truth_frames"]


def frame_rows(frames: np.ndarray) -> dict[int, int]:
    """Row of every frame number.

    Parameters
    ----------
    frames : (T,) array of int
        The table's ``frame`` column.

    Returns
    -------
    dict of int to int
        Frame number to row index (a repeated frame keeps its first row; see
        :func:`check_truth_frames`, which refuses repeats).
    """
    rows: dict[int, int] = {}
    for i, f in enumerate(np.asarray(frames).tolist()):
        rows.setdefault(int(f), i)
    return rows


def check_truth_frames(frames: np.ndarray, path: str | Path, n_frames: int, needed: int) -> None:
    """Refuse a ground-truth table whose ``frame`` column does not match the video.

    Parameters
    ----------
    frames : (T,) array of int
        The table's ``frame`` column.
    path : str or Path
        The table (named in the message).
    n_frames : int
        Frames of the video (``sequence.toml``'s ``n_frames``), named in the messages.
    needed : int
        Frames ``0 .. needed - 1`` are to be tracked or evaluated and must each have a row.

    Raises
    ------
    SequenceError
        No rows, a repeated frame, a negative frame number, or a needed frame missing.
    """
    frames = np.asarray(frames, dtype=np.int64)
    if len(frames) == 0:
        raise SequenceError(
            f"no rows: expected one row per frame (frames 0-{n_frames - 1}); remove the file "
            "to track without ground truth",
            path=path,
        )
    values, counts = np.unique(frames, return_counts=True)
    if np.any(counts > 1):
        twice = int(values[np.argmax(counts > 1)])
        raise SequenceError(
            "the frame column holds this frame more than once (expected one row per frame)",
            path=path,
            frame=twice,
        )
    outside = frames[frames < 0]
    if len(outside):
        raise SequenceError(
            f"the video has frames 0-{n_frames - 1} (sequence.toml), but the table has a row "
            "for this frame: is the frame column shifted?",
            path=path,
            frame=int(outside[0]),
        )
    missing = np.setdiff1d(np.arange(needed), values)
    if len(missing):
        raise SequenceError(
            f"no row for this frame: expected one row for each of frames 0-{needed - 1} "
            f"({len(missing)} missing; the table has {len(frames)} rows)",
            path=path,
            frame=int(missing[0]),
        )
