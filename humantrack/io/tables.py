"""CSV tables of joints and states, one row per frame.

Joints follow anipose's 3D output layout: a ``frame`` column, then ``{marker}_x``,
``{marker}_y``, ``{marker}_z`` for each of the 15 HumanEva markers in millimetres (anipose adds
error and score columns; the readers ignore any extra columns). States have a ``frame`` column
and one column per state entry, named as in :data:`humantrack.body.layout.DOF_NAMES` (mm and
radians). A tracking run's tables add the confidence of every frame,
:data:`CONFIDENCE_COLUMNS` (docs/confidence.md), read by :func:`read_confidence_csv`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.body.layout import DOF_NAMES, MARKER_NAMES
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text

__all__ = [
    "CONFIDENCE_COLUMNS",
    "joint_columns",
    "write_joints_csv",
    "read_joints_csv",
    "write_states_csv",
    "read_states_csv",
    "read_confidence_csv",
]

#: Per-frame confidence columns of a run's ``joints.csv`` and ``poses.csv`` (after the joints or
#: the state): the estimate's cost fused over the views (eq. 7), the share of the silhouette
#: pixels its body covers, fused the same way, then 1 where the track was lost and 1 where the
#: tracker restarted (else 0; docs/confidence.md).
CONFIDENCE_COLUMNS: tuple[str, ...] = ("cost", "explained", "lost", "restarted")


def joint_columns(names: tuple[str, ...] = MARKER_NAMES) -> list[str]:
    """Column names ``{marker}_x, {marker}_y, {marker}_z`` in marker order."""
    return [f"{m}_{axis}" for m in names for axis in "xyz"]


def _frames(frames: np.ndarray | None, n: int) -> np.ndarray:
    if frames is None:
        return np.arange(n)
    frames = np.asarray(frames, dtype=np.int64)
    if frames.shape != (n,):
        raise InputError(f"frames: expected {n} frame numbers, got shape {frames.shape}")
    return frames


def write_joints_csv(
    path: str | Path, joints: np.ndarray, frames: np.ndarray | None = None
) -> None:
    """Write joints (T, 15, 3) mm as a CSV with ``frame`` and anipose-style columns."""
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (len(MARKER_NAMES), 3):
        raise InputError(f"joints: expected shape (T, {len(MARKER_NAMES)}, 3), got {joints.shape}")
    table = pd.DataFrame(joints.reshape(len(joints), -1), columns=joint_columns())
    table.insert(0, "frame", _frames(frames, len(joints)))
    atomic_write_text(path, table.to_csv(index=False, float_format="%.4f"))


def _shown(value: object) -> str:
    """A cell as found, for messages (``nan``, ``inf``, ``'abc'``; not ``np.float64(nan)``)."""
    value = value.item() if isinstance(value, np.generic) else value
    return "an empty cell or nan" if isinstance(value, float) and np.isnan(value) else repr(value)


def _read_csv(path: Path, columns: list[str], what: str) -> tuple[np.ndarray, np.ndarray]:
    if not path.is_file():
        raise InputError(f"{what} file not found", path=path)
    try:
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read as CSV: {exc}", path=path) from None
    missing = [c for c in ["frame", *columns] if c not in table.columns]
    if missing:
        raise InputError(
            f"{what}: missing column(s) {', '.join(missing[:6])}"
            + (f" and {len(missing) - 6} more" if len(missing) > 6 else ""),
            path=path,
            field=missing[0],
        )
    frames = pd.to_numeric(table["frame"], errors="coerce").to_numpy(dtype=np.float64)
    bad_frames = np.flatnonzero(~np.isfinite(frames) | (frames != np.round(frames)))
    if len(bad_frames):
        row = int(bad_frames[0])
        raise InputError(
            f"{what}: expected an integer frame number on line {row + 2}, found "
            f"{_shown(table['frame'].iloc[row])}",
            path=path,
            field="frame",
        )
    # Non-numeric text becomes NaN here and is reported below with the text as found.
    values = table[columns].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
    bad = np.argwhere(~np.isfinite(values))
    if len(bad):
        row, col = bad[0]
        raise InputError(
            f"{what}: expected a finite number, found {_shown(table[columns[col]].iloc[row])}",
            path=path,
            frame=int(frames[row]),
            field=columns[col],
        )
    return frames.astype(np.int64), values


def read_joints_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a joints CSV: returns frame numbers (T,) and joints (T, 15, 3) mm."""
    frames, values = _read_csv(Path(path), joint_columns(), "joints")
    return frames, values.reshape(len(values), len(MARKER_NAMES), 3)


def write_states_csv(
    path: str | Path, states: np.ndarray, frames: np.ndarray | None = None
) -> None:
    """Write states (T, D) as a CSV with ``frame`` and one column per state entry."""
    states = np.asarray(states, dtype=np.float64)
    if states.ndim != 2 or states.shape[1] != len(DOF_NAMES):
        raise InputError(f"states: expected shape (T, {len(DOF_NAMES)}), got {states.shape}")
    table = pd.DataFrame(states, columns=list(DOF_NAMES))
    table.insert(0, "frame", _frames(frames, len(states)))
    atomic_write_text(path, table.to_csv(index=False, float_format="%.9g"))


def read_states_csv(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a states CSV: returns frame numbers (T,) and states (T, D)."""
    return _read_csv(Path(path), list(DOF_NAMES), "states")


def read_confidence_csv(path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Read the confidence of a run's ``joints.csv`` or ``poses.csv``: frame numbers (T,) and
    each of :data:`CONFIDENCE_COLUMNS` (T,) by name (``lost`` and ``restarted`` as bool)."""
    frames, values = _read_csv(Path(path), list(CONFIDENCE_COLUMNS), "confidence")
    out = {name: values[:, i] for i, name in enumerate(CONFIDENCE_COLUMNS)}
    for name in ("lost", "restarted"):
        out[name] = out[name] != 0
    return frames, out
