"""Checks ``humantrack track`` runs before any work: the calibration, settings that depend on the
rig, the ground truth's frame numbers and a resume's checkpoint against its tables.

Each raises one :class:`~humantrack.errors.HumantrackError` naming the file or setting and what
was expected, so a bad input stops the run before the backgrounds are fitted or a file is
written.
"""

from __future__ import annotations

from pathlib import Path

from humantrack.config import TrackConfig
from humantrack.errors import ConfigError, InputError, SequenceError
from humantrack.io.sequence import Sequence as SequenceFolder
from humantrack.io.truth_frames import check_truth_frames
from humantrack.jobs.check import geometry_findings
from humantrack.pipeline.checkpoint import Checkpoint
from humantrack.pipeline.tables import RunTables

__all__ = ["check_calibration", "check_baseline_deltas", "check_truth", "check_resume"]


def check_truth(seq: SequenceFolder, n: int) -> bool:
    """Check ``groundtruth/joints.csv`` and ``groundtruth/states.csv`` (when present) against
    the video (:func:`humantrack.io.truth_frames.check_truth_frames`, frames ``0 .. n - 1``
    tracked); returns whether the sequence has ground-truth joints."""
    joints = seq.ground_truth_joints()
    states = seq.ground_truth_states()
    for name, table in (("joints.csv", joints), ("states.csv", states)):
        if table is not None:
            check_truth_frames(table[0], seq.root / "groundtruth" / name, seq.n_frames, n)
    return joints is not None


def check_calibration(seq: SequenceFolder) -> None:
    """The unit and visibility checks of ``humantrack check`` (:func:`geometry_findings`):
    a failed one stops the run before any work."""
    failed = [str(f) for f in geometry_findings(list(seq.cameras)) if f.level == "fail"]
    if failed:
        raise SequenceError(
            "the calibration fails the checks of `humantrack check`: " + "; ".join(failed),
            path=seq.root / "calibration.toml",
        )


def check_baseline_deltas(seq: SequenceFolder, config: TrackConfig) -> None:
    """A per-camera ``silhouette.background.log10_delta_baseline`` must have one value, or at
    least one per camera (a shorter list is refused rather than reused in a cycle)."""
    value = config.silhouette.background.log10_delta_baseline
    if config.run.silhouettes != "baseline" or isinstance(value, int | float):
        return
    k = len(seq.camera_names)
    if 1 < len(value) < k:
        raise ConfigError(
            f"expected one value or at least {k} (one per camera: {', '.join(seq.camera_names)}), "
            f"found {len(value)}",
            field="silhouette.background.log10_delta_baseline",
        )


def check_resume(
    out: Path, seq: SequenceFolder, ckpt: Checkpoint, n: int, truth: bool, path: Path
) -> None:
    """Refuse a resume that would shorten the run or whose checkpoint does not match the tables
    (checked before any file is touched)."""
    if ckpt.next_frame > seq.n_frames:
        raise InputError(
            f"the checkpoint is after frame {ckpt.next_frame - 1}, but the sequence has "
            f"{seq.n_frames} frames",
            path=path,
            field="next_frame",
        )
    if n < ckpt.next_frame:
        raise InputError(
            f"cannot resume with {n} frames: the run already holds {ckpt.next_frame} tracked "
            f"frames; resume with --frames {ckpt.next_frame} or more (or without --frames) to "
            "keep them, or start again with --force",
            path=out,
        )
    RunTables(out, list(seq.camera_names), truth).check_sizes(
        ckpt.table_sizes, ckpt.next_frame, path
    )
