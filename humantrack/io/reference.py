"""A peer's 3-D keypoints as our 15 markers: Pose2Sim's TRC and anipose's 3-D CSV.

Readers
-------
:func:`read_trc`
    An OpenSim TRC file as Pose2Sim writes it: the header's ``DataRate`` and ``Units`` (``m``,
    ``cm`` or ``mm``), keypoint names over ``X<i> Y<i> Z<i>``, rows ``Frame#`` (1-based; row
    ``Frame# = k`` is our frame ``k - 1``), ``Time`` and coordinates (an empty cell is a missing
    value). Axes ``"y_up"`` (OpenSim's, Pose2Sim's and our ``joints.trc``'s default): TRC
    (X, Y, Z) = world (y, z, x), undone here; ``"z_up"``: the world's own axes.
:func:`read_anipose_csv`
    anipose's ``pose-3d/*.csv``: ``<name>_x, <name>_y, <name>_z`` per keypoint (other columns,
    ``_error``, ``_ncams``, ``_score``, are ignored), the frame in ``fnum`` (or ``frame``, as our
    ``joints.csv``; else the row), and, when anipose aligned the axes to the subject,
    ``M_00 ... M_22`` and ``center_0 ... center_2``: its rows are ``X @ M.T - center`` of the
    calibration's world ``X``, undone here. Lengths are in the calibration's unit
    (``length_unit_mm``).

Both give world millimetres with z up, in our frame numbering (:class:`PeerKeypoints`).

The marker map
--------------
:data:`MARKER_MAP` takes the peer's keypoints to our markers (:data:`MARKER_NAMES`). Names are
compared after :func:`canonical_name` (``LShoulder``, ``left_shoulder`` and ``shoulder_l`` are
all ``lshoulder``), so HALPE / OpenPose (``LHip``, ``Neck``, ``Head``), COCO (``left_hip``) and our
own ``joints.csv`` names are understood. Each marker lists alternatives, tried in order; an
alternative of several keypoints is their midpoint. The first alternative whose keypoints are
all in the file is used:

============  ==========================================  ===================================
marker        alternatives                                remark
============  ==========================================  ===================================
pelvis        pelvis; midpoint of rhip and lhip           detector hips are not joint centres
thorax        thorax; neck; midpoint of the shoulders     ours: between torso top and head base
head          head; headtop                               ours: the top of the head
shoulder_*    lshoulder / rshoulder
elbow_*       lelbow / relbow
wrist_*       lwrist / rwrist
hip_*         lhip / rhip                                 detector hips, not joint centres
knee_*        lknee / rknee
ankle_*       lankle / rankle
============  ==========================================  ===================================

A marker none of whose alternatives the file holds has no counterpart: it is reported and left
out (COCO has no head top; a nose is not one). A peer's keypoints are another system's estimate,
not ground truth.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.body.layout import MARKER_NAMES
from humantrack.errors import InputError

__all__ = [
    "MARKER_MAP",
    "MappedReference",
    "PeerKeypoints",
    "TRC_UNITS_MM",
    "canonical_name",
    "map_to_markers",
    "read_anipose_csv",
    "read_reference",
    "read_trc",
]

#: Length of a TRC ``Units`` value in mm.
TRC_UNITS_MM: dict[str, float] = {"m": 1000.0, "cm": 10.0, "mm": 1.0}
# Which TRC column (X 0, Y 1, Z 2) holds world x, y, z.
_WORLD_FROM_TRC = {"y_up": (2, 0, 1), "z_up": (0, 1, 2)}

#: Our marker -> alternatives (canonical peer names; several = their midpoint), tried in order.
MARKER_MAP: dict[str, tuple[tuple[str, ...], ...]] = {
    "pelvis": (("pelvis",), ("rhip", "lhip")),
    "thorax": (("thorax",), ("neck",), ("rshoulder", "lshoulder")),
    "head": (("head",), ("headtop",)),
    **{
        f"{joint}_{s}": ((f"{s}{joint}",),)
        for s in ("l", "r")
        for joint in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")
    },
}
_SIDES = {"l": "l", "left": "l", "r": "r", "right": "r"}


def canonical_name(name: str) -> str:
    """A keypoint name for the map: lower case, separators dropped, the side first as ``l``
    or ``r`` (``LShoulder``, ``left_shoulder``, ``shoulder_l`` -> ``lshoulder``)."""
    tokens = [t for t in re.split(r"[^a-z0-9]+", name.strip().lower()) if t]
    side = ""
    if len(tokens) > 1 and tokens[0] in _SIDES:
        side, tokens = _SIDES[tokens[0]], tokens[1:]
    elif len(tokens) > 1 and tokens[-1] in _SIDES:
        side, tokens = _SIDES[tokens[-1]], tokens[:-1]
    return side + "".join(tokens)


@dataclass(frozen=True)
class PeerKeypoints:
    """A peer's 3-D keypoints in our world.

    Attributes
    ----------
    path : Path
    names : tuple of str
        The keypoints, as the file names them.
    frames : (T,) ndarray of int
        Our frame numbers (0-based).
    points : (T, K, 3) ndarray
        World mm, z up; NaN where the file has no value.
    rate : float or None
        Frames per second, when the file says.
    note : str
        How the file's units and axes were undone.
    """

    path: Path
    names: tuple[str, ...]
    frames: np.ndarray
    points: np.ndarray
    rate: float | None
    note: str


def _number(cell: str, path: Path, line: int, field: str) -> float:
    if cell.strip() == "":
        return np.nan
    try:
        return float(cell)
    except ValueError:
        raise InputError(
            f"expected a number on line {line}, found {cell!r}", path=path, field=field
        ) from None


def _trc_header(lines: list[str], path: Path) -> tuple[dict[str, str], list[str]]:
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise InputError(
            "not a TRC file: expected 'PathFileType' on line 1 and the header on lines 2-5",
            path=path,
        )
    keys = lines[1].rstrip("\r\n").split("\t")
    values = lines[2].rstrip("\r\n").split("\t")
    header = {k.strip(): v.strip() for k, v in zip(keys, values, strict=False)}
    names = [c.strip() for c in lines[3].rstrip("\r\n").split("\t")[2:] if c.strip()]
    if not names:
        raise InputError("no keypoint names on line 4 (after Frame# and Time)", path=path)
    count = header.get("NumMarkers")
    if count is not None and count.isdigit() and int(count) != len(names):
        raise InputError(
            f"the header says {count} markers, line 4 names {len(names)}",
            path=path,
            field="NumMarkers",
        )
    return header, names


def read_trc(path: str | Path, axes: str = "y_up") -> PeerKeypoints:
    """Read a TRC file's keypoints (see the module notes).

    Parameters
    ----------
    path : str or Path
    axes : {"y_up", "z_up"}
        The file's axes: ``"y_up"`` for TRC (X, Y, Z) = world (y, z, x).

    Raises
    ------
    InputError
        Not a TRC, an unknown ``Units``, a row of the wrong length, a cell that is not a number,
        a ``Frame#`` that is not a whole number >= 1; naming the file, line and field.
    """
    path = Path(path)
    if axes not in _WORLD_FROM_TRC:
        raise InputError(f"axes: expected one of {', '.join(_WORLD_FROM_TRC)}, got {axes!r}")
    if not path.is_file():
        raise InputError("TRC file not found", path=path)
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    header, names = _trc_header(lines, path)
    unit = header.get("Units", "")
    if unit not in TRC_UNITS_MM:
        raise InputError(f"expected Units m, cm or mm, found {unit!r}", path=path, field="Units")
    frames, rows = [], []
    width = 2 + 3 * len(names)
    for lineno, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        cells = line.rstrip("\r\n").split("\t")
        if len(cells) > width and any(c.strip() for c in cells[width:]):
            raise InputError(
                f"expected {width} cells (Frame#, Time, 3 per keypoint) on line {lineno}, "
                f"found {len(cells)}",
                path=path,
            )
        cells += [""] * (width - len(cells))
        frame = _number(cells[0], path, lineno, "Frame#")
        if not np.isfinite(frame) or frame != round(frame) or frame < 1:
            raise InputError(
                f"expected a whole Frame# >= 1 on line {lineno}, found {cells[0]!r}",
                path=path,
                field="Frame#",
            )
        frames.append(int(frame) - 1)
        rows.append([_number(c, path, lineno, "coordinates") for c in cells[2:width]])
    points = np.array(rows, dtype=np.float64).reshape(len(rows), len(names), 3)
    points = points[:, :, list(_WORLD_FROM_TRC[axes])] * TRC_UNITS_MM[unit]
    rate = _rate(header.get("DataRate"), path)
    turn = "TRC (X, Y, Z) = world (y, z, x)" if axes == "y_up" else "world axes"
    note = f"TRC in {unit}, {turn}; Frame# k = frame k - 1"
    return PeerKeypoints(path, tuple(names), np.array(frames, np.int64), points, rate, note)


def _rate(text: str | None, path: Path) -> float | None:
    if text is None:
        return None
    try:
        rate = float(text)
    except ValueError:
        raise InputError(
            f"expected a frame rate, found {text!r}", path=path, field="DataRate"
        ) from None
    return rate if rate > 0 else None


def read_anipose_csv(path: str | Path, length_unit_mm: float = 1.0) -> PeerKeypoints:
    """Read anipose's 3-D CSV (see the module notes); lengths times ``length_unit_mm``.

    Raises
    ------
    InputError
        Not CSV, no ``<name>_x, <name>_y, <name>_z`` columns, a value that is not a number, a
        frame number that is not whole; naming the file, column and line.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("CSV file not found", path=path)
    try:
        table = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read as CSV: {exc}", path=path) from None
    columns = set(table.columns)
    names = [
        str(c)[:-2]
        for c in table.columns
        if str(c).endswith("_x") and {f"{str(c)[:-2]}_y", f"{str(c)[:-2]}_z"} <= columns
    ]
    if not names:
        raise InputError(
            "no keypoint columns: expected <name>_x, <name>_y, <name>_z (anipose's pose-3d CSV)",
            path=path,
        )
    cols = [f"{n}_{a}" for n in names for a in "xyz"]
    values = table[cols].apply(pd.to_numeric, errors="coerce").to_numpy(np.float64)
    bad = np.argwhere(np.isnan(values) & table[cols].notna().to_numpy())
    if len(bad):
        row, col = bad[0]
        raise InputError(
            f"expected a number on line {row + 2}, found {table[cols[col]].iloc[row]!r}",
            path=path,
            field=cols[col],
        )
    points = values.reshape(len(table), len(names), 3)
    note = f"anipose CSV, {length_unit_mm:g} mm per unit"
    matrix = [f"M_{i}{j}" for i in range(3) for j in range(3)]
    centre = [f"center_{i}" for i in range(3)]
    if set(matrix + centre) <= columns and len(table):
        M = table[matrix].iloc[0].to_numpy(np.float64).reshape(3, 3)
        c = table[centre].iloc[0].to_numpy(np.float64)
        points = (points + c) @ M
        if not (np.allclose(M, np.eye(3)) and np.allclose(c, 0.0)):
            note += ", anipose's axis alignment (M, center) undone"
    frames = _csv_frames(table, path)
    return PeerKeypoints(path, tuple(names), frames, points * float(length_unit_mm), None, note)


def _csv_frames(table: pd.DataFrame, path: Path) -> np.ndarray:
    key = next((k for k in ("fnum", "frame") if k in table.columns), None)
    if key is None:
        return np.arange(len(table), dtype=np.int64)
    frames = pd.to_numeric(table[key], errors="coerce").to_numpy(np.float64)
    bad = np.flatnonzero(~np.isfinite(frames) | (frames != np.round(frames)) | (frames < 0))
    if len(bad):
        raise InputError(
            f"expected a whole frame number >= 0 on line {bad[0] + 2}, found "
            f"{table[key].iloc[bad[0]]!r}",
            path=path,
            field=key,
        )
    return frames.astype(np.int64)


def _reference_file(path: Path) -> Path:
    if path.is_file():
        return path
    if not path.is_dir():
        raise InputError("reference not found: expected a .trc or .csv file", path=path)
    for where in (path / "pose-3d", path):
        found = sorted(
            p for p in where.glob("*") if p.is_file() and p.suffix.lower() in (".trc", ".csv")
        )
        if len(found) == 1:
            return found[0]
        if found:
            raise InputError(
                f"several 3-D keypoint files, name one: {', '.join(p.name for p in found)}",
                path=where,
            )
    raise InputError("no .trc or .csv file here or in pose-3d/", path=path)


def read_reference(
    path: str | Path, *, length_unit_mm: float = 1.0, trc_axes: str = "y_up"
) -> PeerKeypoints:
    """A peer's keypoints from a ``.trc`` (:func:`read_trc`) or ``.csv``
    (:func:`read_anipose_csv`), or a trial folder holding one (in ``pose-3d/`` or itself).

    Raises
    ------
    InputError
        Nothing readable, several candidate files, another extension, or the reader's errors.
    """
    path = _reference_file(Path(path))
    suffix = path.suffix.lower()
    if suffix == ".trc":
        return read_trc(path, trc_axes)
    if suffix == ".csv":
        return read_anipose_csv(path, length_unit_mm)
    raise InputError(
        f"expected a .trc (Pose2Sim, OpenSim) or .csv (anipose) file, found {suffix or 'none'}",
        path=path,
    )


@dataclass(frozen=True)
class MappedReference:
    """A peer's keypoints taken to our markers (:func:`map_to_markers`).

    Attributes
    ----------
    frames : (T,) ndarray of int
    markers : (T, 15, 3) ndarray
        World mm in the order of :data:`MARKER_NAMES`; NaN for a marker without counterpart
        and where the peer lacks a value.
    sources : dict of str to tuple of str or None
        Per marker, the peer's keypoints used (as the file names them; several: their
        midpoint), or None when it has no counterpart.
    """

    frames: np.ndarray
    markers: np.ndarray
    sources: dict[str, tuple[str, ...] | None]

    @property
    def mapped(self) -> list[str]:
        """The markers with a counterpart, in marker order."""
        return [m for m in MARKER_NAMES if self.sources[m] is not None]

    @property
    def missing(self) -> list[str]:
        """The markers without a counterpart."""
        return [m for m in MARKER_NAMES if self.sources[m] is None]


def map_to_markers(peer: PeerKeypoints) -> MappedReference:
    """Our 15 markers from a peer's keypoints, through :data:`MARKER_MAP`.

    Raises
    ------
    InputError
        Two of the peer's keypoints have the same canonical name (the map would be ambiguous).
    """
    index: dict[str, int] = {}
    for k, name in enumerate(peer.names):
        key = canonical_name(name)
        if key in index:
            raise InputError(
                f"keypoints {peer.names[index[key]]!r} and {name!r} both read as {key!r}",
                path=peer.path,
                field=name,
            )
        index[key] = k
    markers = np.full((len(peer.frames), len(MARKER_NAMES), 3), np.nan)
    sources: dict[str, tuple[str, ...] | None] = {}
    for m, marker in enumerate(MARKER_NAMES):
        choice = next((alt for alt in MARKER_MAP[marker] if all(a in index for a in alt)), None)
        if choice is None:
            sources[marker] = None
            continue
        cols = [index[a] for a in choice]
        markers[:, m] = peer.points[:, cols].mean(axis=1)
        sources[marker] = tuple(peer.names[c] for c in cols)
    return MappedReference(peer.frames, markers, sources)
