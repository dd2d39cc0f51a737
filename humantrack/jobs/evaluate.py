"""A finished run's errors recomputed from its ``joints.csv`` and the sequence's ground truth.

``humantrack evaluate RUN`` without ``--reference`` runs this: the 3-D error of the 15 markers
and the 2-D error per view (HumanEva's measures, Sigal, Balan and Black, "HumanEva", IJCV 87,
2010), the same figures the run wrote to ``metrics.csv``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.errors import InputError, SequenceError
from humantrack.fileio import atomic_write_text
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.io.tables import joint_columns, read_joints_csv
from humantrack.io.truth_frames import check_truth_frames, frame_rows
from humantrack.pipeline.stages import pose_errors
from humantrack.pipeline.tables import format_row, metrics_columns

__all__ = ["Evaluation", "evaluate_run"]


@dataclass(frozen=True)
class Evaluation:
    """Errors of a run folder against its sequence's ground truth."""

    table: pd.DataFrame
    summary: str


def evaluate_run(run_dir: str | Path, write: bool = True) -> Evaluation:
    """Recompute a run's errors from its ``joints.csv`` and the sequence's ground truth.

    With ``write``, ``metrics.csv`` is rewritten (atomically) from the recomputed errors; for a
    finished run it is byte-identical to the one the run wrote.
    """
    run = Path(run_dir)
    info_path = run / "run.toml"
    if not info_path.is_file():
        raise InputError("not a run folder: run.toml is missing", path=info_path)
    try:
        info = tomllib.loads(info_path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"not a readable run.toml ({exc})", path=info_path) from None
    if not isinstance(info.get("sequence"), str) or not info["sequence"]:
        raise InputError(
            'expected the tracked sequence folder as a string (sequence = "/path")',
            path=info_path,
            field="sequence",
        )
    seq = SequenceFolder(info["sequence"], working_size=int(info.get("working_size", 0)))
    truth = seq.ground_truth_joints()
    if truth is None:
        raise SequenceError(
            "cannot evaluate: the sequence has no ground truth", path=seq.root / "groundtruth"
        )
    if not (run / "joints.csv").is_file():
        raise InputError("not a finished run: joints.csv is missing", path=run / "joints.csv")
    frames, _ = read_joints_csv(run / "joints.csv")  # checks the table, names bad cells
    # Parse again with correctly rounded floats: the errors are then those the run measured.
    header = (run / "joints.csv").open(encoding="utf-8").readline().strip().split(",")
    cols = [header.index(c) for c in joint_columns()]
    exact = np.loadtxt(run / "joints.csv", delimiter=",", skiprows=1, usecols=cols, ndmin=2)
    est = exact.reshape(len(exact), -1, 3)
    gt_path = seq.root / "groundtruth" / "joints.csv"
    if len(frames) == 0:
        raise InputError("no rows: the run tracked no frame", path=run / "joints.csv")
    check_truth_frames(truth[0], gt_path, seq.n_frames, int(frames.max()) + 1)
    gt_index = frame_rows(truth[0])
    missing = [int(f) for f in frames if int(f) not in gt_index]
    if missing:
        raise SequenceError(
            f"no ground-truth joints for frame {missing[0]}",
            path=seq.root / "groundtruth" / "joints.csv",
            frame=missing[0],
        )
    gt = truth[1][[gt_index[int(f)] for f in frames]]
    e3, e2 = pose_errors(est, gt, seq.cameras)
    values = np.column_stack([e3, e2])
    columns = metrics_columns(seq.camera_names)
    if write:
        text = ",".join(["frame", *columns]) + "\n"
        text += "".join(format_row(f, v, "%.6g") for f, v in zip(frames, values, strict=True))
        atomic_write_text(run / "metrics.csv", text)
    table = pd.DataFrame(values, columns=columns)
    table.insert(0, "frame", frames)
    lines = [
        f"{run}: {len(frames)} frames of {info.get('name', seq.info.name)}, "
        f"method {info.get('method', '?')}, seed {info.get('seed', '?')}",
        f"3-D error: mean {e3.mean():.1f} mm, std {e3.std():.1f} mm, max {e3.max():.1f} mm",
        "2-D error (px), mean per view: "
        + ", ".join(f"{c} {e2[:, k].mean():.2f}" for k, c in enumerate(seq.camera_names)),
    ]
    return Evaluation(table, "\n".join(lines))
