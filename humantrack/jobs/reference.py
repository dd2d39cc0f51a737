"""``humantrack evaluate RUN --reference PEER``: a run's joints against a peer's 3-D keypoints.

The peer (a Pose2Sim TRC or an anipose 3-D CSV, :mod:`humantrack.io.reference`) is read into our
world (mm, z up), its keypoints are taken to our 15 markers through the documented map, and the
frames both have are compared marker by marker (:func:`humantrack.metrics.marker_agreement`):
raw, and with each marker's constant offset (its mean over the frames) removed. The peer is
another system's estimate, not ground truth: the numbers say how far two estimates agree.

Written into the run folder (unless ``write=False``)
----------------------------------------------------
``reference_markers.csv``
    Per marker: the peer's keypoints used, frames compared, raw mean / median / max distance,
    the constant offset (x, y, z and its length; reference minus run) and the mean and max
    distance after removing it. Markers without counterpart are left out (the summary names
    them).
``reference_frames.csv``
    Per frame: ``raw_mm`` and ``offset_removed_mm`` (mean over markers), then
    ``<marker>_raw_mm`` and ``<marker>_offset_removed_mm``.
``reference.rrd``
    The peer's skeleton beside the run's (:mod:`humantrack.record.reference`), with the run
    recording's ids: ``rerun track.rrd reference.rrd`` shows them together.

Units of an anipose CSV are the calibration's: the sequence's ``[source] length_unit_mm`` when
``humantrack convert`` recorded it, else millimetres.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.body.layout import MARKER_NAMES
from humantrack.camera import Camera, read_calibration_toml
from humantrack.errors import InputError
from humantrack.fileio import atomic_write_text
from humantrack.io.reference import map_to_markers, read_reference
from humantrack.io.tables import read_joints_csv
from humantrack.metrics import marker_agreement
from humantrack.record.reference import record_reference

__all__ = ["ReferenceComparison", "compare_with_reference"]

NOT_TRUTH = (
    "The reference is another system's estimate, not ground truth: these numbers say how far "
    "two estimates agree, not how accurate either is."
)


@dataclass(frozen=True)
class ReferenceComparison:
    """What :func:`compare_with_reference` found.

    Attributes
    ----------
    markers : pandas.DataFrame
        One row per compared marker (see the module notes).
    frames : pandas.DataFrame
        One row per compared frame.
    summary : str
        The printed report.
    written : list of Path
    """

    markers: pd.DataFrame
    frames: pd.DataFrame
    summary: str
    written: list[Path]


def _run_info(run: Path) -> dict:
    path = run / "run.toml"
    if not path.is_file():
        raise InputError("not a run folder: run.toml is missing", path=path)
    return tomllib.loads(path.read_text(encoding="utf-8"))


def _sequence_unit_and_cameras(info: dict) -> tuple[float, str, list[Camera]]:
    """The calibration's length unit in mm (for an anipose CSV) and the cameras, from the
    sequence the run tracked when it is still there."""
    root = Path(info.get("sequence", ""))
    unit, how = 1.0, "mm (the sequence does not say otherwise)"
    seq_toml = root / "sequence.toml"
    if seq_toml.is_file():
        try:
            source = tomllib.loads(seq_toml.read_text(encoding="utf-8")).get("source", {})
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise InputError(f"cannot parse as TOML: {exc}", path=seq_toml) from None
        if isinstance(source.get("length_unit_mm"), int | float):
            unit = float(source["length_unit_mm"])
            how = f"{unit:g} mm per unit (the sequence's calibration)"
    calib = root / "calibration.toml"
    cameras = read_calibration_toml(calib) if calib.is_file() else []
    return unit, how, cameras


def _nan_stat(stat, values) -> float:
    """``stat`` of the finite values (NaN when there are none), without NumPy's warnings."""
    values = np.asarray(values, dtype=np.float64)
    finite = values[np.isfinite(values)]
    return float(stat(finite)) if finite.size else float("nan")


def _per_column(stat, values: np.ndarray) -> np.ndarray:
    """:func:`_nan_stat` of every column of a (T, M) array, (M,)."""
    return np.array([_nan_stat(stat, values[:, k]) for k in range(values.shape[1])])


def _tables(frames, sources, names, agreement) -> tuple[pd.DataFrame, pd.DataFrame]:
    raw_m, aligned_m = agreement.per_marker()
    offset = agreement.offset
    markers = pd.DataFrame(
        {
            "marker": names,
            "reference": ["+".join(sources[m]) for m in names],
            "frames": agreement.frames_seen(),
            "raw_mean_mm": raw_m,
            "raw_median_mm": _per_column(np.median, agreement.raw),
            "raw_max_mm": _per_column(np.max, agreement.raw),
            "offset_x_mm": offset[:, 0],
            "offset_y_mm": offset[:, 1],
            "offset_z_mm": offset[:, 2],
            "offset_mm": np.linalg.norm(offset, axis=1),
            "offset_removed_mean_mm": aligned_m,
            "offset_removed_max_mm": _per_column(np.max, agreement.aligned),
        }
    )
    raw_f, aligned_f = agreement.per_frame()
    columns = {"frame": frames, "raw_mm": raw_f, "offset_removed_mm": aligned_f}
    for k, m in enumerate(names):
        columns[f"{m}_raw_mm"] = agreement.raw[:, k]
        columns[f"{m}_offset_removed_mm"] = agreement.aligned[:, k]
    return markers, pd.DataFrame(columns)


def _summary(run, peer, note, markers, frames_table, missing, extra) -> str:
    w = max(12, *(len(r) + 2 for r in markers["reference"]))
    lines = [
        f"{run}: {len(frames_table)} frames compared with {peer.path} ({note})",
        NOT_TRUTH,
        "",
        f"{'marker':<12}{'reference':<{w}}{'raw mm':>9}{'offset mm':>11}{'offset removed mm':>19}",
    ]
    for row in markers.itertuples():
        lines.append(
            f"{row.marker:<12}{row.reference:<{w}}{row.raw_mean_mm:>9.1f}{row.offset_mm:>11.1f}"
            f"{row.offset_removed_mean_mm:>19.1f}"
        )
    raw, aligned = (_nan_stat(np.mean, frames_table[c]) for c in ("raw_mm", "offset_removed_mm"))
    lines.append(f"{'all':<{12 + w}}{raw:>9.1f}{'':>11}{aligned:>19.1f}")
    lines.append("(means over frames; offset: the marker's mean of reference minus run)")
    if missing:
        lines.append(f"no counterpart in the reference, left out: {', '.join(missing)}")
    if extra:
        lines.append(extra)
    return "\n".join(lines)


def compare_with_reference(
    run_dir: str | Path, reference: str | Path, *, write: bool = True
) -> ReferenceComparison:
    """Compare a run folder's ``joints.csv`` with a peer's 3-D keypoints (module notes).

    Parameters
    ----------
    run_dir : str or Path
        A folder written by ``humantrack track``.
    reference : str or Path
        A ``.trc`` (Pose2Sim; metres, Y up), an anipose ``.csv``, or a trial folder holding
        one in ``pose-3d/``.
    write : bool
        Write the two tables and the recording into the run folder.

    Raises
    ------
    InputError
        Not a run folder, an unreadable reference, a frame rate other than the run's, no frame
        in common, or no marker with a counterpart; naming the file and what was expected.
    """
    run = Path(run_dir)
    info = _run_info(run)
    run_frames, joints = read_joints_csv(run / "joints.csv")
    unit, unit_how, cameras = _sequence_unit_and_cameras(info)
    peer = read_reference(reference, length_unit_mm=unit)
    fps = float(info.get("fps", 0.0))
    if peer.rate is not None and fps > 0 and abs(peer.rate - fps) > 1e-6 * fps:
        raise InputError(
            f"the reference has {peer.rate:g} frames/s and the run {fps:g}: resample one of "
            "them first",
            path=peer.path,
            field="DataRate",
        )
    common, run_idx, peer_idx = np.intersect1d(run_frames, peer.frames, return_indices=True)
    if not len(common):
        raise InputError(
            f"no frame in common: the run has frames {run_frames.min()}-{run_frames.max()}, "
            f"the reference {peer.frames.min()}-{peer.frames.max()}",
            path=peer.path,
        )
    mapped = map_to_markers(peer)
    names = mapped.mapped
    if not names:
        raise InputError(
            f"none of our markers has a counterpart among the reference's keypoints "
            f"({', '.join(peer.names)}); see humantrack.io.reference.MARKER_MAP",
            path=peer.path,
        )
    cols = [MARKER_NAMES.index(m) for m in names]
    agreement = marker_agreement(joints[run_idx][:, cols], mapped.markers[peer_idx][:, cols])
    markers, frames_table = _tables(common, mapped.sources, names, agreement)
    note = peer.note + (f"; {unit_how}" if peer.path.suffix.lower() == ".csv" else "")
    left = sorted(set(peer.frames) - set(common))
    extra = f"reference frames without a run frame: {len(left)}" if left else ""
    written = []
    if write:
        for name, table in (("reference_markers", markers), ("reference_frames", frames_table)):
            atomic_write_text(run / f"{name}.csv", table.to_csv(index=False, float_format="%.3f"))
            written.append(run / f"{name}.csv")
        record_id = f"{info.get('name', run.name)}-{info.get('fingerprint', '')}"
        written.append(
            record_reference(
                run / "reference.rrd",
                common,
                joints[run_idx],
                mapped.markers[peer_idx],
                peer.points[peer_idx],
                agreement.per_frame(),
                cameras=cameras,
                recording_id=record_id,
            )
        )
    summary = _summary(run, peer, note, markers, frames_table, mapped.missing, extra)
    if written:
        summary += "\nwritten: " + ", ".join(p.name for p in written)
        shown = [p for p in (run / "track.rrd", run / "reference.rrd") if p.is_file()]
        summary += f"\n  open the recording with:  rerun {' '.join(map(str, shown))}"
    return ReferenceComparison(markers, frames_table, summary, written)
