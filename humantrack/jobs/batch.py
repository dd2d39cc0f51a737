"""``humantrack batch``: track every trial of a session folder, one cell per trial.

A session is a folder of trials, nested up to three levels (a lab's session / participant /
trial). A trial is either one of our sequence folders (``sequence.toml``), or a folder that
``convert`` reads, with its frames in ``videos/`` (or ``video/``): a Pose2Sim or anipose trial,
whose calibration may be the session's shared ``calibration/`` folder, or an EasyMocap folder.
Folders whose names start with ``.`` or ``_``, and ``calibration/`` folders, are not searched.

Each trial is one cell (:mod:`humantrack.pipeline.executor`): :func:`track_trial` converts it
when needed (into ``OUT/_converted/<trial>/``, once), tracks it into ``OUT/<trial>/`` with the
same outputs as ``track``, and compares the run with the trial's ground truth or, where there is
none, with a peer's 3-D keypoints in the trial's ``pose-3d/`` folder. One summary table,
``OUT/batch.csv``, is rewritten as each cell finishes: trial, frames, status, seconds, mean
3-D error or peer agreement, and the message of a trial that failed. A failed trial does not
stop the others. With ``resume``, a complete trial is skipped and a half-done one resumes from
its checkpoint.
"""

from __future__ import annotations

import logging
import socket
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from humantrack.config import TrackConfig
from humantrack.errors import InputError, SequenceError
from humantrack.fileio import atomic_write_text
from humantrack.io.convert import convert
from humantrack.io.peers import peer_format
from humantrack.pipeline.executor import Cell, CellOutcome, Executor, SerialExecutor
from humantrack.pipeline.trial_backgrounds import same_rig

__all__ = [
    "Trial",
    "find_trials",
    "track_trial",
    "sequence_of",
    "shared_backgrounds",
    "write_summary",
    "batch",
    "SUMMARY_COLUMNS",
    "CONVERTED",
]

log = logging.getLogger("humantrack")

#: Columns of ``batch.csv``.
SUMMARY_COLUMNS = (
    "trial",
    "frames",
    "status",
    "seconds",
    "mean_error_3d_mm",
    "peer_raw_mm",
    "peer_offset_removed_mm",
    "host",
    "message",
)
#: The folder of ``OUT`` that holds the converted copies of trials in other layouts.
CONVERTED = "_converted"
_VIDEO_DIRS = ("videos", "video")
_MAX_DEPTH = 3


@dataclass(frozen=True)
class Trial:
    """One trial of a session.

    Attributes
    ----------
    name : str
        Its path relative to the session, with ``/`` (the session's own name when the session
        is itself a trial); also the run folder under ``OUT``.
    path : Path
        The trial folder (absolute).
    layout : str
        ``"humantrack"`` (a sequence folder) or the ``convert`` layout that reads it.
    reference : Path or None
        The folder holding a peer's 3-D keypoints (``pose-3d/``) when there is one.
    """

    name: str
    path: Path
    layout: str
    reference: Path | None


def _trial_layout(folder: Path) -> str | None:
    if (folder / "sequence.toml").is_file():
        return "humantrack"
    if not any((folder / d).is_dir() for d in _VIDEO_DIRS):
        return None
    return peer_format(folder)


def _as_trial(folder: Path, name: str, layout: str) -> Trial:
    pose3d = folder / "pose-3d"
    has_peer = pose3d.is_dir() and any(
        p.suffix.lower() in (".trc", ".csv") for p in pose3d.iterdir()
    )
    return Trial(name, folder.resolve(), layout, pose3d.resolve() if has_peer else None)


def find_trials(session: str | Path) -> list[Trial]:
    """Every trial under ``session`` (module notes), sorted by name.

    Raises
    ------
    SequenceError
        ``session`` is not a folder, or holds no trial.
    """
    root = Path(session)
    if not root.is_dir():
        raise SequenceError("not a folder", path=root)
    layout = _trial_layout(root)
    if layout is not None:
        return [_as_trial(root, root.resolve().name, layout)]
    found: list[Trial] = []

    def walk(folder: Path, depth: int) -> None:
        for sub in sorted(p for p in folder.iterdir() if p.is_dir()):
            if sub.name.startswith((".", "_")) or sub.name == "calibration":
                continue
            kind = _trial_layout(sub)
            if kind is not None:
                found.append(_as_trial(sub, sub.relative_to(root).as_posix(), kind))
            elif depth < _MAX_DEPTH:
                walk(sub, depth + 1)

    walk(root, 1)
    if not found:
        raise SequenceError(
            "no trial found: expected folders (up to three levels down) holding sequence.toml, "
            "or videos/ with a calibration that convert reads (Pose2Sim, anipose, EasyMocap)",
            path=root,
        )
    return found


def _mean_error(run: Path) -> float:
    metrics = run / "metrics.csv"
    if not metrics.is_file():
        return float("nan")
    return float(pd.read_csv(metrics)["error_3d_mm"].mean())


def _frames_done(run: Path) -> int:
    joints = run / "joints.csv"
    if not joints.is_file():
        return 0
    return max(sum(1 for _ in joints.open(encoding="utf-8")) - 1, 0)


def sequence_of(trial: Trial, out_root: str | Path) -> Path:
    """The trial's sequence folder: the trial itself, or its converted copy under
    ``out_root/_converted/<trial>`` (converted once, when missing)."""
    if trial.layout == "humantrack":
        return trial.path
    sequence = Path(out_root) / CONVERTED / trial.name
    if not (sequence / "sequence.toml").is_file():
        sequence.parent.mkdir(parents=True, exist_ok=True)
        convert(trial.path, sequence, trial.layout, force=True)
    return sequence


def shared_backgrounds(
    trials: list[Trial], out_root: str | Path, config: TrackConfig
) -> dict[str, TrackConfig]:
    """Per trial, ``config`` with ``silhouette.background.other_trials`` set to the session's
    other trials filmed by the same rig (:func:`~humantrack.pipeline.trial_backgrounds.same_rig`),
    as absolute sequence folders; trials are converted first where needed."""
    from humantrack.io.sequence import Sequence as SequenceFolder

    folders = {t.name: sequence_of(t, out_root) for t in trials}
    cameras = {name: SequenceFolder(path).full_cameras for name, path in folders.items()}
    out = {}
    for trial in trials:
        mine = cameras[trial.name]
        others = tuple(
            str(folders[o.name].resolve())
            for o in trials
            if o.name != trial.name and same_rig(mine, cameras[o.name])
        )
        bg = replace(config.silhouette.background, other_trials=others)
        out[trial.name] = replace(config, silhouette=replace(config.silhouette, background=bg))
    return out


def track_trial(
    trial: Trial,
    out_root: str | Path,
    config: TrackConfig,
    resume: bool = False,
    force: bool = False,
) -> dict[str, object]:
    """One batch cell: convert (when needed), track and compare one trial; returns its row of
    ``batch.csv`` (without the time and host, which the executor measures).

    A pure function of its arguments: it reads the trial folder and writes only under
    ``out_root/<trial>`` and ``out_root/_converted/<trial>``.

    Raises
    ------
    InputError
        The trial folder is not visible from the machine running the cell (every worker must
        see the inputs at the same path), or any error of ``convert`` or ``track``.
    """
    from humantrack.jobs.reference import compare_with_reference
    from humantrack.jobs.track import run_track

    if not trial.path.is_dir():
        raise InputError(
            f"the trial folder is not visible from {socket.gethostname()}: every worker must "
            "see the inputs at the same path (a shared file system)",
            path=trial.path,
        )
    out_root = Path(out_root)
    run = out_root / trial.name
    sequence = trial.path
    sequence = sequence_of(trial, out_root)
    again = resume and (run / "checkpoint.npz").is_file()
    fresh = force or (resume and not again)
    result = run_track(sequence, run, config, resume=again, force=fresh, console=False)
    if not again:
        status = "tracked"
    elif result.start >= result.frames:
        status = "complete, skipped"
    else:
        status = f"resumed at frame {result.start}"
    row: dict[str, object] = {
        "trial": trial.name,
        "frames": _frames_done(run),
        "status": status,
        "mean_error_3d_mm": _mean_error(run),
        "peer_raw_mm": float("nan"),
        "peer_offset_removed_mm": float("nan"),
        "message": "",
    }
    if trial.reference is not None:
        comparison = compare_with_reference(run, trial.path, write=True)
        frames = comparison.frames
        row["peer_raw_mm"] = float(np.nanmean(frames["raw_mm"]))
        row["peer_offset_removed_mm"] = float(np.nanmean(frames["offset_removed_mm"]))
    return row


def _row(trial: Trial, outcome: CellOutcome | None) -> dict[str, object]:
    if outcome is None:
        base = {c: float("nan") for c in SUMMARY_COLUMNS}
        return {**base, "trial": trial.name, "status": "not run", "host": "", "message": ""}
    if outcome.ok:
        return {**outcome.value, "seconds": outcome.seconds, "host": outcome.host}
    base = {c: float("nan") for c in SUMMARY_COLUMNS}
    return {
        **base,
        "trial": trial.name,
        "frames": 0,
        "status": "failed",
        "seconds": outcome.seconds,
        "host": outcome.host,
        "message": outcome.error,
    }


def write_summary(path: Path, trials: list[Trial], done: dict[str, CellOutcome]) -> pd.DataFrame:
    """Write ``batch.csv`` (one row per trial, in trial order; unfinished ones "not run")."""
    table = pd.DataFrame([_row(t, done.get(t.name)) for t in trials], columns=SUMMARY_COLUMNS)
    atomic_write_text(path, table.to_csv(index=False, float_format="%.2f"))
    return table


def batch(
    session: str | Path,
    out_dir: str | Path,
    config: TrackConfig,
    executor: Executor | None = None,
    resume: bool = False,
    force: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
    report: Callable[[str], None] = log.info,
    share_backgrounds: bool = False,
) -> pd.DataFrame:
    """Track every trial of ``session`` into ``out_dir`` (module notes); returns the summary.

    Parameters
    ----------
    session, out_dir : str or Path
    config : TrackConfig
        The settings of every trial.
    executor : Executor, optional
        Where the cells run (default: serially in this process).
    resume : bool
        Skip the complete trials and resume the half-done ones from their checkpoints.
    force : bool
        Track every trial again, replacing its previous run.
    progress : callable, optional
        ``progress("trials", done, total)`` after each trial.
    report : callable
        Gets one line per finished trial.
    share_backgrounds : bool
        Give every trial the session's other trials of the same rig as
        ``silhouette.background.other_trials`` (:func:`shared_backgrounds`): where a trial has
        no plates and the person stood still, another trial shows the room.

    Raises
    ------
    SequenceError
        No trial under ``session``, or ``out_dir`` inside one of the trials.
    """
    trials = find_trials(session)
    out = Path(out_dir).resolve()
    for trial in trials:
        if out == trial.path or trial.path in out.parents:
            raise SequenceError(
                f"the output folder is inside the trial {trial.name}; choose a folder outside "
                "the session's trials",
                path=out,
            )
    out.mkdir(parents=True, exist_ok=True)
    executor = SerialExecutor() if executor is None else executor
    summary_path = out / "batch.csv"
    done: dict[str, CellOutcome] = {}
    configs = (
        shared_backgrounds(trials, out, config)
        if share_backgrounds
        else {t.name: config for t in trials}
    )
    cells = [Cell(t.name, track_trial, (t, out, configs[t.name], resume, force)) for t in trials]
    report(f"{len(trials)} trials under {Path(session).resolve()}, on {executor.name}")
    if progress is not None:
        progress("trials", 0, len(cells))

    def on_done(outcome: CellOutcome) -> None:
        done[outcome.key] = outcome
        write_summary(summary_path, trials, done)
        what = outcome.value["status"] if outcome.ok else f"failed: {outcome.error}"
        report(f"{outcome.key}: {what} ({outcome.seconds:.1f} s)")
        if progress is not None:
            progress("trials", len(done), len(cells))

    try:
        executor.run(cells, on_done)
    finally:
        table = write_summary(summary_path, trials, done)
    return table
