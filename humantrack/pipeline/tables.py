"""The files a tracking run writes, row by row: CSV tables that grow safely, and the OpenSim TRC.

Per-frame results are appended, one complete line per ``write`` call, to CSV files that are
flushed every frame; :meth:`AppendingCsv.sync` makes them durable and returns their size, which a
checkpoint stores. A resumed run cuts every table back to the size its checkpoint recorded (rows
written after the checkpoint are recomputed) and appends from there, so an interrupted and resumed
run writes exactly the bytes of an uninterrupted one. Memory does not grow with the run: nothing
is kept per frame.

Tables of a run folder
----------------------
``joints.csv``
    ``frame`` then ``{marker}_x, {marker}_y, {marker}_z`` (mm) for the 15 HumanEva markers:
    anipose's layout, read by :func:`humantrack.io.tables.read_joints_csv`; then the frame's
    confidence, ``cost``, ``explained``, ``lost`` and ``restarted``
    (:data:`~humantrack.io.tables.CONFIDENCE_COLUMNS`, docs/confidence.md, read by
    :func:`humantrack.io.tables.read_confidence_csv`).
``poses.csv``
    ``frame`` then one column per state entry (:data:`humantrack.body.layout.DOF_NAMES`, mm and
    radians), read by :func:`humantrack.io.tables.read_states_csv`; then the confidence
    columns as in ``joints.csv``.
``views.csv``
    ``frame``, ``theta_<cam>`` (the view weights used for the frame) and ``cost_<cam>`` (the
    estimate's per-view cost E_k, eq. 8).
``metrics.csv`` (with ground truth)
    ``frame``, ``error_3d_mm`` (HumanEva mean marker distance) and ``error_2d_px_<cam>``.
``joints.trc``
    The joints in OpenSim's TRC format (:func:`write_trc`), written when the run completes: mm,
    Y up by default (TRC (X, Y, Z) = world (y, z, x), as Pose2Sim writes it), or the world's z up
    with ``output.trc_axes = "z_up"``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from humantrack.body.layout import DOF_NAMES, MARKER_NAMES
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text
from humantrack.io.tables import CONFIDENCE_COLUMNS, joint_columns

__all__ = [
    "JOINT_DECIMALS",
    "TRC_AXES",
    "AppendingCsv",
    "RunTables",
    "metrics_columns",
    "views_columns",
    "format_row",
    "write_trc",
]


#: Decimals of the joints table (mm); the run's errors are measured on the joints so rounded.
JOINT_DECIMALS = 4


def metrics_columns(cameras: Sequence[str]) -> list[str]:
    """Columns of ``metrics.csv`` after ``frame``."""
    return ["error_3d_mm"] + [f"error_2d_px_{c}" for c in cameras]


def views_columns(cameras: Sequence[str]) -> list[str]:
    """Columns of ``views.csv`` after ``frame``."""
    return [f"theta_{c}" for c in cameras] + [f"cost_{c}" for c in cameras]


def format_row(frame: int, values: np.ndarray, fmt: str) -> str:
    """One CSV line: the frame number then ``values`` formatted with ``fmt`` (e.g. ``%.4f``)."""
    cells = [str(int(frame))] + [fmt % float(v) for v in np.ravel(values)]
    return ",".join(cells) + "\n"


class AppendingCsv:
    """A CSV file that grows one line per frame and can be cut back to a recorded size.

    Parameters
    ----------
    path : Path
    columns : sequence of str
        Columns after ``frame``.
    fmt : str
        printf-style format of every value.
    """

    def __init__(self, path: str | Path, columns: Sequence[str], fmt: str) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.fmt = fmt
        self.header = ",".join(["frame", *self.columns]) + "\n"
        self._fh = None

    def open(self, keep_bytes: int | None = None) -> None:
        """Start a new file (``keep_bytes`` None) or cut an existing one to ``keep_bytes``."""
        if keep_bytes is None:
            atomic_write_text(self.path, self.header)
        else:
            if not self.path.is_file():
                raise InputError("cannot resume: the table is missing", path=self.path)
            size = self.path.stat().st_size
            with open(self.path, "rb") as fh:
                head = fh.read(len(self.header.encode()))
            if size < keep_bytes or head != self.header.encode():
                raise InputError(
                    f"cannot resume: expected at least {keep_bytes} bytes starting with the "
                    f"header {self.header.strip()!r}, found {size} bytes",
                    path=self.path,
                )
            os.truncate(self.path, keep_bytes)
        self._fh = open(self.path, "a", encoding="utf-8", newline="\n")  # noqa: SIM115

    def append(self, frame: int, values: np.ndarray) -> None:
        """Append the row of one frame (one write of a complete line, then a flush)."""
        if self._fh is None:
            raise RuntimeError(f"{self.path}: append before open")
        values = np.ravel(values)
        if len(values) != len(self.columns):
            raise InputError(f"{self.path.name}: expected {len(self.columns)} values")
        self._fh.write(format_row(frame, values, self.fmt))
        self._fh.flush()

    def sync(self) -> int:
        """Make the rows written so far durable; returns the file size in bytes."""
        if self._fh is None:
            return self.path.stat().st_size
        self._fh.flush()
        os.fsync(self._fh.fileno())
        return self._fh.tell()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.flush()
            self._fh.close()
            self._fh = None


class RunTables:
    """The per-frame tables of a run folder (see the module notes).

    Parameters
    ----------
    folder : Path
    cameras : sequence of str
    with_metrics : bool
        Write ``metrics.csv`` (the sequence has ground-truth joints).
    """

    def __init__(self, folder: str | Path, cameras: Sequence[str], with_metrics: bool) -> None:
        folder = Path(folder)
        self.tables = {
            "joints": AppendingCsv(
                folder / "joints.csv",
                [*joint_columns(), *CONFIDENCE_COLUMNS],
                f"%.{JOINT_DECIMALS}f",
            ),
            "poses": AppendingCsv(folder / "poses.csv", [*DOF_NAMES, *CONFIDENCE_COLUMNS], "%.9g"),
            "views": AppendingCsv(folder / "views.csv", views_columns(cameras), "%.6g"),
        }
        if with_metrics:
            self.tables["metrics"] = AppendingCsv(
                folder / "metrics.csv", metrics_columns(cameras), "%.6g"
            )

    def check_sizes(self, sizes: dict[str, int], next_frame: int, checkpoint: Path) -> None:
        """Refuse a checkpoint's table sizes unless every table holds, in its first ``sizes``
        bytes, its header and exactly the rows of frames ``0 .. next_frame - 1`` in order.

        Nothing is written: a resumed run calls this before touching any file, so a damaged
        checkpoint (``checkpoint``, named in the message) leaves the folder as it was.

        Raises
        ------
        InputError
            A table missing from ``sizes`` or from the folder, or a size that does not end
            after the row of frame ``next_frame - 1``.
        """
        extra = sorted(set(sizes) - set(self.tables))
        if extra:
            raise InputError(
                f"the checkpoint names tables this run does not write: {', '.join(extra)}",
                path=checkpoint,
                field="table_sizes",
            )
        for name, table in self.tables.items():
            _check_prefix(table, sizes.get(name), next_frame, checkpoint)

    def open(self, sizes: dict[str, int] | None = None) -> None:
        """New tables, or (``sizes`` from a checkpoint) existing ones cut back to those sizes."""
        for name, table in self.tables.items():
            table.open(None if sizes is None else sizes.get(name, len(table.header)))

    def append(self, name: str, frame: int, values: np.ndarray) -> None:
        self.tables[name].append(frame, values)

    def sync(self) -> dict[str, int]:
        """Sizes of every table after making it durable (for a checkpoint)."""
        return {name: table.sync() for name, table in self.tables.items()}

    def close(self) -> None:
        for table in self.tables.values():
            table.close()


def _check_prefix(table: AppendingCsv, size: int | None, rows: int, checkpoint: Path) -> None:
    """The first ``size`` bytes of ``table`` are its header and the rows of frames
    ``0 .. rows - 1`` (see :meth:`RunTables.check_sizes`)."""
    what = f"the checkpoint says {table.path.name} holds frames 0-{rows - 1} in {size} bytes"
    if size is None:
        raise InputError(f"no size for {table.path.name}", path=checkpoint, field="table_sizes")
    if not table.path.is_file():
        raise InputError(f"cannot resume: {what}, but the table is missing", path=table.path)
    actual = table.path.stat().st_size
    if not len(table.header) <= size <= actual:
        raise InputError(
            f"cannot resume: {what}, but the table has {actual} bytes (start again with --force)",
            path=checkpoint,
            field="table_sizes",
        )
    with open(table.path, "rb") as fh:
        head = fh.read(size)
    lines = head.split(b"\n")
    frames = []
    for line in lines[1:-1]:
        cell = line.split(b",", 1)[0]
        frames.append(int(cell) if cell.isdigit() else -1)
    if lines[0] + b"\n" != table.header.encode() or lines[-1] != b"" or frames != list(range(rows)):
        found = f"{len(frames)} rows" + (f" (frames {frames[0]}-{frames[-1]})" if frames else "")
        raise InputError(
            f"cannot resume: {what}, but they hold {found}: the checkpoint does not match the "
            "tables (start again with --force)",
            path=checkpoint,
            field="table_sizes",
        )


#: Axis orders of a TRC file: which world axes (0 x, 1 y, 2 z) its X, Y, Z columns hold.
TRC_AXES: dict[str, tuple[int, int, int]] = {"y_up": (1, 2, 0), "z_up": (0, 1, 2)}


def write_trc(
    trc_path: str | Path,
    joints_csv: str | Path,
    fps: float,
    names: Sequence[str] = MARKER_NAMES,
    axes: str = "y_up",
) -> int:
    """Write the joints of ``joints_csv`` (mm, world z up) as an OpenSim TRC file, atomically.

    The header is OpenSim's: ``PathFileType 4 (X/Y/Z)``, then ``DataRate, CameraRate, NumFrames,
    NumMarkers, Units, OrigDataRate, OrigDataStartFrame, OrigNumFrames`` (``Units`` is ``mm``),
    the marker names over ``X<i> Y<i> Z<i>`` column labels, and one row per frame: ``Frame#``
    (1-based: frame ``f`` of the run is ``Frame# f + 1``), ``Time`` (``f / fps``, s) and the
    coordinates in mm. The file is streamed from the CSV; returns the number of frames.

    Parameters
    ----------
    trc_path, joints_csv : str or Path
    fps : float
    names : sequence of str
        The markers, in the CSV's order.
    axes : {"y_up", "z_up"}
        ``"y_up"`` (OpenSim's convention, as Pose2Sim writes it): TRC (X, Y, Z) = world
        (y, z, x), a rotation of the axes, so Y is up. ``"z_up"``: the world axes unchanged.
    """
    if axes not in TRC_AXES:
        raise InputError(f"axes: expected one of {', '.join(TRC_AXES)}, got {axes!r}")
    order = TRC_AXES[axes]
    trc_path, joints_csv = Path(trc_path), Path(joints_csv)
    columns = joint_columns(tuple(names))
    with open(joints_csv, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
        if header[1 : len(columns) + 1] != columns or header[0] != "frame":
            raise InputError("not a joints table: unexpected columns", path=joints_csv)
        rows = []
        for line in fh:
            cells = line.rstrip("\n").split(",")
            if len(cells) != len(header):
                raise InputError("incomplete row", path=joints_csv, frame=len(rows))
            frame = int(cells[0])
            xyz = cells[1 : len(columns) + 1]  # not the confidence columns after them
            coords = [xyz[3 * m + a] for m in range(len(names)) for a in order]
            rows.append(f"{frame + 1}\t{frame / fps:.6f}\t" + "\t".join(coords))
    n = len(rows)
    start = rows[0].split("\t", 1)[0] if rows else "1"
    lines = [
        f"PathFileType\t4\t(X/Y/Z)\t{trc_path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        f"{fps:.2f}\t{fps:.2f}\t{n}\t{len(names)}\tmm\t{fps:.2f}\t{start}\t{n}",
        "Frame#\tTime\t" + "\t".join(f"{m}\t\t" for m in names).rstrip("\t"),
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, len(names) + 1)),
        "",
        *rows,
    ]
    atomic_write_text(trc_path, "\n".join(lines) + "\n")
    return n
